// Applying a cfg: Torque's per-frame formula local_T = D_T * P * F * R * F^-1,
// R = C * Rbvh * C^T, on small rigs built in code, with expected rotations worked out by
// hand in the comments (images of basis vectors), and the identity check on real files.
#include <gtest/gtest.h>

#include "cfg/apply.h"
#include "tests/test_util.h"

namespace bvhfit {
namespace {

using C = BvhChannel;

// A BVH joint with the given channels; columns are assigned by MakeBvh.
BvhJoint J(const std::string& name, int parent, const Vec3& offset, std::vector<BvhChannel> channels) {
  BvhJoint j;
  j.name = name;
  j.parent = parent;
  j.offset = offset;
  j.channels = std::move(channels);
  return j;
}

RawBvh MakeBvh(std::vector<BvhJoint> joints, const std::vector<std::vector<double>>& rows) {
  RawBvh bvh;
  bvh.joints = std::move(joints);
  int column = 0;
  for (BvhJoint& j : bvh.joints) {
    j.first_column = column;
    column += static_cast<int>(j.channels.size());
  }
  bvh.num_columns = column;
  bvh.num_frames = static_cast<std::int64_t>(rows.size());
  bvh.frame_time_s = 1.0 / 30;
  for (const auto& row : rows) {
    EXPECT_EQ(static_cast<int>(row.size()), column);
    bvh.values.insert(bvh.values.end(), row.begin(), row.end());
  }
  return bvh;
}

const std::vector<BvhChannel> kRoot6 = {C::kXposition, C::kYposition, C::kZposition,
                                        C::kZrotation, C::kXrotation, C::kYrotation};
const std::vector<BvhChannel> kZxy = {C::kZrotation, C::kXrotation, C::kYrotation};

CfgLine Line(int s, int t, EulerDeg a = {}, EulerDeg b = {}, EulerDeg c = {}, EulerDeg d = {}) {
  CfgLine line;
  line.source = s;
  line.target = t;
  line.pose_a = a;
  line.pose_b = b;
  line.fix_a = c;
  line.fix_b = d;
  return line;
}

void ExpectMaps(const Quat& q, const Vec3& from, const Vec3& to) {
  EXPECT_LT((q * from - to).norm(), 1e-9) << "maps " << from.transpose() << " to " << (q * from).transpose()
                                          << ", expected " << to.transpose();
}

// Target: node 0 "root" with rest rotation D0 = Rz(90); node 1 "arm" with D1 = Rx(90),
// offset (1,0,0); node 2 "tip" (no cfg line) with rest Ry(45), offset (0,2,0).
Rig TorqueRig() {
  Rig rig;
  rig.path = "torque_rig";
  rig.format = "bvh";
  rig.skeleton.Add("root", kNoParent, Transform{RotZ(DegToRad(90)), Vec3(0, 0, 0)});
  rig.skeleton.Add("arm", 0, Transform{RotX(DegToRad(90)), Vec3(1, 0, 0)});
  rig.skeleton.Add("tip", 1, Transform{RotY(DegToRad(45)), Vec3(0, 2, 0)});
  return rig;
}

// Source: root (6 channels, ZXY) and one child with ZXY rotations.
// Frame 0: root at (10,20,30), root Xrotation 90; child Zrotation 30.
RawBvh TorqueSource() {
  return MakeBvh({J("Hips", kNoParent, Vec3(0, 0, 0), kRoot6), J("Arm", 0, Vec3(0, 5, 0), kZxy)},
                 {{10, 20, 30, /*Z*/ 0, /*X*/ 90, /*Y*/ 0, /*Z*/ 30, 0, 0}});
}

Cfg TorqueCfg() {
  Cfg cfg;
  cfg.comment = "# hand-made";
  // Root: P = M(0,0,90) = Rz(-90), toEuler(inverse(D0)): the blog's Kork-style root line.
  cfg.lines.push_back(Line(0, 0, {0, 0, 90}));
  // Arm: the blog's shoulder line P = M(0,90,0) = Ry(-90), F = M(0,-90,0) = Ry(90).
  cfg.lines.push_back(Line(1, 1, {0, 90, 0}, {}, {0, -90, 0}));
  return cfg;
}

TEST(ApplyTorque, HandComputedLocalsWithIdentityC) {
  const Rig rig = TorqueRig();
  const RawBvh bvh = TorqueSource();
  ApplyOptions options;  // C = I, scale 1, non-classic (no bones skipped here)
  std::vector<Transform> local;
  ApplyFrame(bvh, rig, TorqueCfg(), options, 0, &local);
  ASSERT_EQ(local.size(), 3u);

  // Root: D0 * P * F * R * F^-1 = Rz(90) * Rz(-90) * I * Rx(90) * I = Rx(90):
  // y -> z, z -> -y, x -> x.
  ExpectMaps(local[0].rotation, Vec3::UnitY(), Vec3::UnitZ());
  ExpectMaps(local[0].rotation, Vec3::UnitZ(), -Vec3::UnitY());
  ExpectMaps(local[0].rotation, Vec3::UnitX(), Vec3::UnitX());
  // Root translation replaced by C * p * scale = (10,20,30).
  EXPECT_LT((local[0].translation - Vec3(10, 20, 30)).norm(), 1e-12);

  // Arm: D1 * P * F * R * F^-1 = Rx(90) * Ry(-90) * Ry(90) * Rz(30) * Ry(-90)
  //                            = Rx(90) * Rz(30) * Ry(-90).
  // x: Ry(-90) x = (0,0,1); Rz(30) keeps it; Rx(90) (0,0,1) = (0,-1,0).
  // y: Ry(-90) y = y; Rz(30) y = (-1/2, sqrt3/2, 0); Rx(90) -> (-1/2, 0, sqrt3/2).
  ExpectMaps(local[1].rotation, Vec3::UnitX(), Vec3(0, -1, 0));
  ExpectMaps(local[1].rotation, Vec3::UnitY(), Vec3(-0.5, 0, std::sqrt(3.0) / 2));
  // Non-root nodes keep their rest translation; nodes without a line keep their rest.
  EXPECT_LT((local[1].translation - Vec3(1, 0, 0)).norm(), 1e-12);
  EXPECT_QUAT_NEAR(local[2].rotation, RotY(DegToRad(45)), 1e-12);
  EXPECT_LT((local[2].translation - Vec3(0, 2, 0)).norm(), 1e-12);
}

TEST(ApplyTorque, HandComputedLocalsWithTorqueC) {
  const Rig rig = TorqueRig();
  const RawBvh bvh = TorqueSource();
  ApplyOptions options;
  options.target_from_source_axes = TorqueZUpFromYUp();  // (x,y,z) -> (-x,z,y)
  options.scale = 0.5;
  std::vector<Transform> local;
  ApplyFrame(bvh, rig, TorqueCfg(), options, 0, &local);

  // Root: R = C Rx(90) C^T is 90 degrees about C x = (-1,0,0), i.e. Rx(-90).
  // local = Rz(90) Rz(-90) Rx(-90) = Rx(-90): y -> -z, z -> y.
  ExpectMaps(local[0].rotation, Vec3::UnitY(), -Vec3::UnitZ());
  ExpectMaps(local[0].rotation, Vec3::UnitZ(), Vec3::UnitY());
  // Translation: C (10,20,30) * 0.5 = (-10,30,20) * 0.5 = (-5,15,10).
  EXPECT_LT((local[0].translation - Vec3(-5, 15, 10)).norm(), 1e-12);

  // Arm: R = C Rz(30) C^T is 30 degrees about C z = (0,1,0): Ry(30).
  // local = Rx(90) Ry(-90) Ry(90) Ry(30) Ry(-90) = Rx(90) Ry(-60).
  // x: Ry(-60) x = (cos60, 0, sin60) = (1/2, 0, sqrt3/2); Rx(90) -> (1/2, -sqrt3/2, 0).
  // y: unchanged by Ry; Rx(90) y = z.
  ExpectMaps(local[1].rotation, Vec3::UnitX(), Vec3(0.5, -std::sqrt(3.0) / 2, 0));
  ExpectMaps(local[1].rotation, Vec3::UnitY(), Vec3::UnitZ());
}

TEST(ApplyTorque, TwoEulersPerSlotMultiplyInOrder) {
  // P = M(a) * M(b) with a = (90,0,0), b = (0,90,0): Rx(-90) * Ry(-90).
  // With D = I (node 0 of a fresh rig), F = I and R = I: local = Rx(-90) Ry(-90).
  // x: Ry(-90) x = (0,0,1); Rx(-90) (0,0,1) = (0, 1, 0)   [Rx(-90): y -> -z, z -> y]
  Rig rig;
  rig.path = "one";
  rig.skeleton.Add("n", kNoParent, Transform::Identity());
  const RawBvh bvh = MakeBvh({J("Hips", kNoParent, Vec3::Zero(), kRoot6)}, {{0, 0, 0, 0, 0, 0}});
  Cfg cfg;
  cfg.lines.push_back(Line(0, 0, {90, 0, 0}, {0, 90, 0}));
  std::vector<Transform> local;
  ApplyFrame(bvh, rig, cfg, ApplyOptions{}, 0, &local);
  ExpectMaps(local[0].rotation, Vec3::UnitX(), Vec3::UnitY());
  // The reverse product Ry(-90) Rx(-90) would send x to (0,0,1) instead.
  EXPECT_GT((local[0].rotation * Vec3::UnitX() - Vec3::UnitZ()).norm(), 1.0);
}

TEST(ApplyTorque, RootTranslationIsTheWorldPositionUnderAncestors) {
  // Target: "Armature" (rest Rx(-90), at (0,0,1)) above "hips" (rest offset (0,3,0)).
  Rig rig;
  rig.path = "armature";
  rig.skeleton.Add("Armature", kNoParent, Transform{RotX(DegToRad(-90)), Vec3(0, 0, 1)});
  rig.skeleton.Add("hips", 0, Transform{Quat::Identity(), Vec3(0, 3, 0)});
  const RawBvh bvh = MakeBvh({J("Hips", kNoParent, Vec3::Zero(), kRoot6)}, {{4, 5, 6, 0, 0, 0}, {-1, 2, 0, 0, 0, 0}});
  Cfg cfg;
  cfg.lines.push_back(Line(0, 1));
  for (bool classic : {true, false}) {
    ApplyOptions options;
    options.classic = classic;
    options.scale = 2.0;
    TargetMotion motion;
    ASSERT_TRUE(ApplyCfg(bvh, rig, cfg, options, &motion).ok());
    ASSERT_EQ(motion.num_frames, 2);
    for (int f = 0; f < 2; ++f) {
      std::vector<Transform> local(motion.Frame(f), motion.Frame(f) + motion.num_nodes), world;
      LocalToWorld(rig.skeleton, local, &world);
      const Vec3 p(bvh.Row(f)[0], bvh.Row(f)[1], bvh.Row(f)[2]);
      EXPECT_LT((world[1].translation - 2.0 * p).norm(), 1e-12) << "frame " << f;
      // The Armature itself is not driven.
      EXPECT_LT((local[0].translation - Vec3(0, 0, 1)).norm(), 1e-12);
    }
  }
}

// Source chain: root -> a -> b -> c, local Z rotations 0, 10, 20, 30 degrees.
RawBvh ChainSource() {
  return MakeBvh({J("root", kNoParent, Vec3::Zero(), kRoot6), J("a", 0, Vec3(0, 1, 0), kZxy),
                  J("b", 1, Vec3(0, 1, 0), kZxy), J("c", 2, Vec3(0, 1, 0), kZxy)},
                 {{0, 0, 0, 0, 0, 0, 10, 0, 0, 20, 0, 0, 30, 0, 0}});
}

TEST(ApplyTorque, SkippedSourceBonesAreComposedUnlessClassic) {
  Rig rig;
  rig.path = "two";
  rig.skeleton.Add("hips", kNoParent, Transform::Identity());
  rig.skeleton.Add("hand", 0, Transform{Quat::Identity(), Vec3(0, 3, 0)});
  Cfg cfg;
  cfg.lines.push_back(Line(0, 0));
  cfg.lines.push_back(Line(3, 1));  // a and b are helpers that no line names
  const RawBvh bvh = ChainSource();
  std::vector<Transform> local;
  ApplyOptions options;
  ApplyFrame(bvh, rig, cfg, options, 0, &local);
  // Non-classic: R(a) R(b) R(c) = Rz(10+20+30) = Rz(60).
  EXPECT_QUAT_NEAR(local[1].rotation, RotZ(DegToRad(60)), 1e-12);
  options.classic = true;
  ApplyFrame(bvh, rig, cfg, options, 0, &local);
  // Torque: R(c) alone.
  EXPECT_QUAT_NEAR(local[1].rotation, RotZ(DegToRad(30)), 1e-12);
}

TEST(ApplyTorque, DummyRootIsFollowedUnlessClassic) {
  // Bandai-style: an unmapped dummy root at (1,2,3) turned Ry(90); the mapped hips sit
  // at offset (1,0,0) under it, so in the BVH world at (1,2,3) + Ry(90)(1,0,0) = (1,2,2)
  // [Ry(90) x = (0,0,-1)], and their world rotation is Ry(90) * own (= identity).
  const RawBvh bvh = MakeBvh({J("joint_Root", kNoParent, Vec3::Zero(), kRoot6), J("Hips", 0, Vec3(1, 0, 0), kZxy)},
                             {{1, 2, 3, 0, 0, 90, 0, 0, 0}});
  Rig rig;
  rig.path = "one";
  rig.skeleton.Add("hips", kNoParent, Transform{Quat::Identity(), Vec3(0, 7, 0)});
  Cfg cfg;
  cfg.lines.push_back(Line(1, 0));
  std::vector<Transform> local;
  ApplyOptions options;
  ApplyFrame(bvh, rig, cfg, options, 0, &local);
  EXPECT_LT((local[0].translation - Vec3(1, 2, 2)).norm(), 1e-12);
  EXPECT_QUAT_NEAR(local[0].rotation, RotY(DegToRad(90)), 1e-12);
  options.classic = true;  // no line names BVH joint 0: Torque moves nothing
  ApplyFrame(bvh, rig, cfg, options, 0, &local);
  EXPECT_LT((local[0].translation - Vec3(0, 7, 0)).norm(), 1e-12);
  EXPECT_QUAT_NEAR(local[0].rotation, Quat::Identity(), 1e-12);
}

TEST(ApplyValidate, ErrorsNameTheCfgLine) {
  const Rig rig = TorqueRig();
  const RawBvh bvh = TorqueSource();
  Cfg cfg;
  ASSERT_TRUE(ParseCfg("#\n0;0;(0,0,0);(0,0,0);(0,0,0);(0,0,0);\n2;1;(0,0,0);(0,0,0);(0,0,0);(0,0,0);\n", "bad.cfg", &cfg).ok());
  Status s = ValidateCfg(cfg, bvh, rig, "bad.cfg");
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.message().rfind("bad.cfg:3:1: source bone index 2 does not exist", 0), 0u) << s.message();

  ASSERT_TRUE(ParseCfg("#\n0;3;(0,0,0);(0,0,0);(0,0,0);(0,0,0);\n", "bad.cfg", &cfg).ok());
  s = ValidateCfg(cfg, bvh, rig, "bad.cfg");
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.message().rfind("bad.cfg:2: target node index 3 does not exist", 0), 0u) << s.message();

  ASSERT_TRUE(ParseCfg("#\n0;1;(0,0,0);(0,0,0);(0,0,0);(0,0,0);\n\n1;1;(0,0,0);(0,0,0);(0,0,0);(0,0,0);\n", "bad.cfg", &cfg).ok());
  s = ValidateCfg(cfg, bvh, rig, "bad.cfg");
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.message().rfind("bad.cfg:4: target node 1 (arm) is already driven by line 2", 0), 0u) << s.message();

  ASSERT_TRUE(ParseCfg("# only a comment\n", "empty.cfg", &cfg).ok());
  EXPECT_FALSE(ValidateCfg(cfg, bvh, rig, "empty.cfg").ok());
  TargetMotion motion;
  EXPECT_FALSE(ApplyCfg(bvh, rig, cfg, ApplyOptions{}, &motion).ok());
}

bool HasNonRootPositionChannels(const RawBvh& bvh) {
  for (int j = 1; j < bvh.num_joints(); ++j) {
    for (BvhChannel c : bvh.joints[j].channels) {
      if (c == C::kXposition || c == C::kYposition || c == C::kZposition) return true;
    }
  }
  return false;
}

TEST(ApplyIdentity, BvhOntoItsOwnSkeletonReturnsTheMotion) {
  // Every real BVH whose non-root joints have rotation channels only (position channels
  // on other joints move them away from the rest offset the target keeps).
  int files = 0;
  for (const std::string& path : testing::AllSharedBvhFiles()) {
    RawBvh bvh;
    ASSERT_TRUE(ReadBvhFile(path, BvhReadOptions{}, &bvh).ok()) << path;
    if (HasNonRootPositionChannels(bvh)) continue;
    ++files;
    const Rig rig = RigFromBvh(bvh, path);
    Cfg cfg;
    for (int j = 0; j < bvh.num_joints(); ++j) cfg.lines.push_back(Line(j, j));
    for (bool classic : {false, true}) {
      ApplyOptions options;
      options.classic = classic;
      TargetMotion motion;
      ASSERT_TRUE(ApplyCfg(bvh, rig, cfg, options, &motion).ok());
      ASSERT_EQ(motion.num_frames, bvh.num_frames);
      double extent = 1.0;
      for (const Vec3& p : RestWorldPositions(rig.skeleton)) extent = std::max(extent, p.norm());
      double worst = 0.0;
      std::vector<Transform> bvh_local, bvh_world, out_local, out_world;
      for (std::int64_t f = 0; f < bvh.num_frames; ++f) {
        BvhFrameLocal(bvh, f, &bvh_local);
        LocalToWorld(rig.skeleton, bvh_local, &bvh_world);
        out_local.assign(motion.Frame(f), motion.Frame(f) + motion.num_nodes);
        LocalToWorld(rig.skeleton, out_local, &out_world);
        for (int j = 0; j < rig.skeleton.size(); ++j) {
          worst = std::max(worst, (out_world[j].translation - bvh_world[j].translation).norm());
        }
      }
      EXPECT_LT(worst, 1e-9 * extent) << path << (classic ? " classic" : "");
    }
  }
  EXPECT_GE(files, 8);
}

}  // namespace
}  // namespace bvhfit
