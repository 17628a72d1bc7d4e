// BVH output of a retargeted motion: the written file, read back by the project's BVH
// reader (an independent forward implementation of the channels), must put every joint
// where the motion puts it, and its zero pose must be the rig's rest pose.
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <random>

#include <gtest/gtest.h>

#include "cfg/apply.h"

#include "src/io.h"
#include "src/rig_measure.h"
#include "tests/rig_motion.h"
#include "tests/solved_pair.h"
#include "tests/test_util.h"
#include "tools/app/app.h"
#include "tools/app/app_solve.h"
#include "tools/app/output.h"

namespace bvhfit {
namespace {

using testing::SharedDataset;

// Random poses around the rest pose in every frame; node `carrier` (the root line's target) also moves.
TargetMotion RandomMotion(const Rig& rig, int frames, int carrier, unsigned seed) {
  return testing::RandomRigMotion(rig, frames, carrier, seed, 1.0 / 24, 0);
}

std::vector<Transform> MotionWorld(const Rig& rig, const TargetMotion& m, int f) {
  std::vector<Transform> local(m.Frame(f), m.Frame(f) + m.num_nodes), world;
  LocalToWorld(rig.skeleton, local, &world);
  return world;
}

TEST(OutputBvh, ZxyEulerRoundTrip) {
  std::mt19937 rng(5);
  std::normal_distribution<double> n(0, 1);
  for (int i = 0; i < 1000; ++i) {
    const Mat3 r = Quat(n(rng), n(rng), n(rng), n(rng)).normalized().toRotationMatrix();
    const Vec3 zxy = app::ZxyEulerDeg(r);
    const Mat3 back = (RotZ(DegToRad(zxy[0])) * RotX(DegToRad(zxy[1])) * RotY(DegToRad(zxy[2]))).toRotationMatrix();
    EXPECT_LT((back - r).norm(), 1e-9);
  }
  // Hand value: Rz(90) alone gives z = 90, x = y = 0.
  const Vec3 z90 = app::ZxyEulerDeg(RotZ(DegToRad(90)).toRotationMatrix());
  EXPECT_NEAR(z90[0], 90, 1e-9);
  EXPECT_NEAR(z90[1], 0, 1e-9);
  EXPECT_NEAR(z90[2], 0, 1e-9);
}

std::uint64_t Bits(double v) {
  std::uint64_t b;
  std::memcpy(&b, &v, sizeof b);
  return b;
}

// The writer's Euler conversion straight from the quaternion (issue 16) against the plain one
// through Eigen's matrix: the same bits, on the channel rotations the BVH writer forms
// (G_parent^-1 * G_joint, G = world * rest_world^-1) for real clips on every shared glTF rig,
// and at and around gimbal lock, where the fast path tests |sin x| < 1 instead of cos x.
void ExpectSameEulerBits(const Quat& q, const std::string& what) {
  const Vec3 plain = app::ZxyEulerDeg(q.toRotationMatrix());
  const Vec3 fast = app::ZxyEulerDegOfUnitQuat(q);
  for (int k = 0; k < 3; ++k) {
    ASSERT_EQ(Bits(plain[k]), Bits(fast[k])) << what << " angle " << k << ": " << plain[k] << " vs " << fast[k];
  }
}

TEST(OutputBvh, ZxyEulerFromTheQuaternionHasThePlainBitsOnRealClips) {
  const char* rigs[] = {"gltf/quaternius_cc0/RobotExpressive_robot.glb", "gltf/quaternius_cc0/Wizard.glb",
                        "gltf/raylib_cc0/girl.glb", "gltf/khronos_cesium/CesiumMan_embedded.gltf",
                        "gltf/khronos_cesium/RiggedFigure.glb"};
  const char* clips[] = {"bvh/assimp_cmu/01_01.bvh", "bvh/makehuman_cmu/10_01_cmu_biovision_style.bvh",
                         "bvh/bandai_namco/dataset-1_walk_normal_002.bvh"};
  std::int64_t compared = 0;
  for (const char* rig : rigs) {
    for (const char* clip : clips) {
      const app::SolvedPair solved = testing::SolveWithRetargetDefaults(SharedDataset(clip), SharedDataset(rig));
      ApplyOptions apply;
      apply.target_from_source_axes = solved.options.target_from_source_axes;
      apply.scale = solved.options.scale;
      const ApplyPlan plan = MakeApplyPlan(solved.source, solved.rig, solved.cfg, apply);
      ApplyScratch scratch;
      const Skeleton& skel = solved.rig.skeleton;
      const std::vector<Transform> rest_world = RestWorld(skel);
      std::vector<Transform> local(plan.target_rest_local.size()), world;
      std::vector<Quat> moved(skel.size());
      for (std::int64_t f = 0; f < solved.source.num_frames; f += 3) {
        ApplyPlannedFrame(plan, solved.source, f, &scratch, local.data());
        LocalToWorld(skel, local, &world);
        for (int j = 0; j < skel.size(); ++j) moved[j] = (world[j].rotation * rest_world[j].rotation.conjugate()).normalized();
        for (int j = 0; j < skel.size(); ++j) {
          const int p = skel.parents[j];
          const Quat channel = (p == kNoParent ? moved[j] : Quat(moved[p].conjugate() * moved[j])).normalized();
          ExpectSameEulerBits(channel, std::string(clip) + " -> " + rig);
          ++compared;
        }
      }
    }
  }
  std::printf("  %lld channel rotations: the same Euler bits\n", static_cast<long long>(compared));
  EXPECT_GT(compared, 100000);
}

TEST(OutputBvh, ZxyEulerFromTheQuaternionHasThePlainBitsAtGimbalLock) {
  const double h = std::sqrt(0.5);
  ExpectSameEulerBits(Quat(h, h, 0, 0), "x = +90");
  ExpectSameEulerBits(Quat(h, -h, 0, 0), "x = -90");
  ExpectSameEulerBits(Quat(1, 0, 0, 0), "identity");
  const double nan = std::numeric_limits<double>::quiet_NaN();
  ExpectSameEulerBits(Quat(nan, 0, 0, 0), "NaN");
  std::mt19937 rng(16);
  std::uniform_real_distribution<double> angle(-M_PI, M_PI), tiny(-1e-7, 1e-7);
  for (int i = 0; i < 20000; ++i) {
    const double x = (i % 2 ? 0.5 : -0.5) * M_PI + (i % 3 == 0 ? 0.0 : tiny(rng));
    const Quat q = (RotZ(angle(rng)) * RotX(x) * RotY(angle(rng))).normalized();
    ExpectSameEulerBits(q, "near gimbal " + std::to_string(i));
  }
}

struct RigCase {
  const char* path;
  RestSource rest;
  const char* carrier;  // node that takes the root translation
};

TEST(OutputBvh, WrittenFilePlaysTheSameWorldPositions) {
  const RigCase cases[] = {
      {"gltf/quaternius_cc0/Wizard.glb", RestSource::kBind, "Root"},
      {"gltf/quaternius_cc0/Wizard.glb", RestSource::kNode, "Hips"},
      {"gltf/khronos_cesium/RiggedFigure.glb", RestSource::kBind, "torso_joint_1"},
      {"gltf/khronos_cesium/CesiumMan_embedded.gltf", RestSource::kBind, "joint_2"},
      {"gltf/raylib_cc0/girl.glb", RestSource::kBind, "Root"},
      {"bvh/assimp_cmu/01_01.bvh", RestSource::kNode, "Hips"},
      {"bvh/bandai_namco/dataset-1_walk_normal_002.bvh", RestSource::kNode, "Hips"},
  };
  testing::TempDir dir;
  for (const RigCase& c : cases) {
    SCOPED_TRACE(c.path);
    Rig rig;
    ASSERT_TRUE(testing::LoadSharedRig(c.path, c.rest, &rig));
    const int carrier = rig.skeleton.Find(c.carrier);
    ASSERT_GE(carrier, 0);
    const TargetMotion motion = RandomMotion(rig, 5, carrier, 17);
    const std::string out = dir.File("out.bvh");
    const Status s = app::WriteTargetMotion(out, rig, motion, "random");
    ASSERT_TRUE(s.ok()) << s.message();
    RawBvh bvh;
    BvhReadOptions read_options;
    read_options.position_mode = PositionMode::kReplace;  // what Blender, three.js and Assimp do
    const Status r = ReadBvhFile(out, read_options, &bvh);
    ASSERT_TRUE(r.ok()) << r.message();
    ASSERT_EQ(bvh.num_frames, motion.num_frames);
    EXPECT_NEAR(bvh.frame_time_s, motion.frame_time_s, 1e-6);
    EXPECT_EQ(bvh.joints[0].channels.size(), 6u);
    // The BVH root is the hips side: containers above it are folded into it, so every
    // rig node but those ancestors is a BVH joint (by name), and none is left out.
    const int root = rig.format == "gltf" ? FindPelvis(rig.skeleton) : 0;
    EXPECT_EQ(bvh.joints[0].name, rig.skeleton.names[root]);
    std::vector<int> node_of(bvh.num_joints(), -1);
    for (int i = 0; i < bvh.num_joints(); ++i) {
      for (int j = 0; j < rig.skeleton.size(); ++j) {
        if (rig.skeleton.names[j] == bvh.joints[i].name) node_of[i] = j;
      }
      ASSERT_GE(node_of[i], 0) << bvh.joints[i].name;
    }
    int ancestors = 0;
    for (int a = rig.skeleton.parents[root]; a != kNoParent; a = rig.skeleton.parents[a]) ++ancestors;
    EXPECT_EQ(bvh.num_joints(), rig.skeleton.size() - ancestors);
    double extent = 1e-9;
    const std::vector<Vec3> rest = RestWorldPositions(rig.skeleton);
    for (const Vec3& p : rest) extent = std::max(extent, p.norm());
    // Zero pose = rest pose relative to the root (rest rotations folded into world-aligned
    // offsets; the root and joints with position channels have OFFSET 0 0 0).
    const std::vector<Vec3> zero = RestWorldPositions(BvhSkeleton(bvh));
    for (int i = 1; i < bvh.num_joints(); ++i) {
      bool rigid = true;
      for (int a = i; a > 0; a = bvh.joints[a].parent) rigid = rigid && bvh.joints[a].channels.size() == 3;
      if (bvh.joints[i].channels.size() == 6) EXPECT_EQ(bvh.joints[i].offset, Vec3::Zero()) << bvh.joints[i].name;
      if (!rigid) continue;
      EXPECT_LT((zero[i] - (rest[node_of[i]] - rest[node_of[0]])).norm(), 1e-5 * extent) << bvh.joints[i].name;
    }
    // Every frame: every joint sits where the motion puts it, also nodes outside the
    // carrier's subtree (IK targets under a container), which get position channels.
    const Skeleton read = BvhSkeleton(bvh);
    std::vector<Transform> local, world;
    for (int f = 0; f < motion.num_frames; ++f) {
      BvhFrameLocal(bvh, f, &local);
      LocalToWorld(read, local, &world);
      const std::vector<Transform> expected = MotionWorld(rig, motion, f);
      for (int i = 0; i < bvh.num_joints(); ++i) {
        EXPECT_LT((world[i].translation - expected[node_of[i]].translation).norm(), 1e-5 * extent)
            << "frame " << f << " joint " << bvh.joints[i].name;
      }
    }
  }
}

TEST(OutputBvh, EndSitesHaveTheBonesLength) {
  // Blender warns about (and draws nothing for) zero-length End Sites: every leaf gets its
  // bone's real length. RobotExpressive's LowerLeg has no child joint; the detached IK
  // Foot node marks where it ends, so its End Site points there.
  for (const char* path : {"gltf/quaternius_cc0/RobotExpressive_robot.glb", "gltf/raylib_cc0/girl.glb",
                           "gltf/khronos_cesium/CesiumMan_embedded.gltf", "gltf/quaternius_cc0/Wizard.glb"}) {
    SCOPED_TRACE(path);
    Rig rig;
    ASSERT_TRUE(LoadRig(SharedDataset(path), RigLoadOptions{}, &rig).ok());
    const TargetMotion motion = RandomMotion(rig, 2, -1, 3);
    RawBvh bvh;
    ASSERT_TRUE(app::TargetMotionToBvh(rig, motion, &bvh).ok());
    const double median = MedianSegmentLength(rig.skeleton, RestWorld(rig.skeleton));
    int sites = 0;
    for (const BvhJoint& j : bvh.joints) {
      for (const Vec3& e : j.end_sites) {
        EXPECT_GT(e.norm(), 0.05 * median) << j.name;
        ++sites;
      }
    }
    EXPECT_GT(sites, 4);
  }
  Rig robot;
  ASSERT_TRUE(LoadRig(SharedDataset("gltf/quaternius_cc0/RobotExpressive_robot.glb"), RigLoadOptions{}, &robot).ok());
  RawBvh bvh;
  ASSERT_TRUE(app::TargetMotionToBvh(robot, RandomMotion(robot, 1, -1, 4), &bvh).ok());
  const std::vector<Vec3> rest = RestWorldPositions(robot.skeleton);
  const int shin = robot.skeleton.Find("LowerLeg.L"), foot = robot.skeleton.Find("Foot.L");
  ASSERT_GE(shin, 0);
  ASSERT_GE(foot, 0);
  for (const BvhJoint& j : bvh.joints) {
    if (j.name != "LowerLeg.L") continue;
    ASSERT_EQ(j.end_sites.size(), 1u);
    EXPECT_LT((rest[shin] + j.end_sites[0] - rest[foot]).norm(), 1e-6);
  }
}

TEST(OutputBvh, FrameByFrameWriterMatchesTheWholeMotion) {
  // WriteAppliedMotion makes .bvh rows one frame at a time and takes the translation
  // carrier from the cfg instead of scanning the motion: the bytes must be those of
  // ApplyCfg + WriteTargetMotion. Rigs where the carrier is the root (a BVH), below an
  // armature node (girl, Wizard), and RobotExpressive with its IK feet under the root.
  const char* rigs[] = {"bvh/makehuman_cmu/02_02_cmu_daz.bvh", "gltf/raylib_cc0/girl.glb",
                        "gltf/quaternius_cc0/Wizard.glb", "gltf/quaternius_cc0/RobotExpressive_robot.glb"};
  RawBvh source;
  ASSERT_TRUE(ReadBvhFile(SharedDataset("bvh/assimp_cmu/01_01.bvh"), BvhReadOptions{}, &source).ok());
  source.num_frames = 40;  // enough motion, quick
  source.values.resize(static_cast<size_t>(source.num_columns) * 40);
  testing::TempDir dir;
  for (const char* path : rigs) {
    SCOPED_TRACE(path);
    Rig rig;
    ASSERT_TRUE(LoadRig(SharedDataset(path), RigLoadOptions{}, &rig).ok());
    app::SolvedPair solved;
    SolveOptions options;
    std::string note;
    ASSERT_TRUE(app::TargetAxesFromOption("auto", rig, &options.target_from_source_axes, &note).ok());
    ASSERT_TRUE(app::MapAndSolve(source, rig, MapOptions{}, options, &solved).ok());
    for (bool classic : {false, true}) {
      ApplyOptions apply;
      apply.target_from_source_axes = options.target_from_source_axes;
      apply.scale = 0.05;
      apply.classic = classic;
      TargetMotion motion;
      ASSERT_TRUE(ApplyCfg(source, rig, solved.cfg, apply, &motion).ok());
      const std::string whole = dir.File("whole.bvh"), streamed = dir.File("streamed.bvh");
      ASSERT_TRUE(app::WriteTargetMotion(whole, rig, motion, "clip").ok());
      const Status s = app::WriteAppliedMotion(streamed, source, rig, solved.cfg, apply, "clip");
      ASSERT_TRUE(s.ok()) << s.message();
      std::string a, b;
      ASSERT_TRUE(ReadFileToString(whole, &a).ok());
      ASSERT_TRUE(ReadFileToString(streamed, &b).ok());
      EXPECT_GT(a.size(), 1000u);
      EXPECT_TRUE(a == b) << "classic " << classic << ": " << a.size() << " vs " << b.size() << " bytes";
    }
  }
}

TEST(OutputBvh, ErrorsWriteNothing) {
  testing::TempDir dir;
  Rig rig;
  ASSERT_TRUE(LoadRig(SharedDataset("bvh/biovision_classic/example1.bvh"), RigLoadOptions{}, &rig).ok());
  const TargetMotion motion = RandomMotion(rig, 2, 0, 1);
  Status s = app::WriteTargetMotion(dir.File("out.xyz"), rig, motion, "x");
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("unknown output format '.xyz'"), std::string::npos);
  // .fbx is written into a copy of an Assimp rig's scene; a BVH rig has none.
  s = app::WriteTargetMotion(dir.File("out.fbx"), rig, motion, "x");
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("is a bvh rig"), std::string::npos) << s.message();
  // glTF output rewrites a glTF target; a BVH target cannot give one.
  s = app::WriteTargetMotion(dir.File("out.glb"), rig, motion, "x");
  EXPECT_FALSE(s.ok());
  EXPECT_FALSE(testing::FileExists(dir.File("out.glb")));
  TargetMotion empty = motion;
  empty.num_frames = 0;
  empty.local.clear();
  EXPECT_FALSE(app::WriteTargetMotion(dir.File("out.bvh"), rig, empty, "x").ok());
  EXPECT_FALSE(testing::FileExists(dir.File("out.bvh")));
}

}  // namespace
}  // namespace bvhfit
