// Loading target rigs: every glTF in ../shared/datasets/gltf and every BVH. Expected joint
// counts and poses come from ../shared/datasets/SOURCES.txt (measured there by independent
// Python readers), not from this code.
#include <set>

#include <gtest/gtest.h>

#include "src/quat_io.h"
#include "src/rig.h"
#include "src/rig_measure.h"
#include "tests/test_util.h"

namespace bvhfit {
namespace {

using testing::SharedDataset;

struct GltfCase {
  const char* path;
  int skin_joints;      // SOURCES.txt
  int ancestors;        // non-joint nodes above the joints (counted by hand in the JSON)
};

const GltfCase kGltf[] = {
    {"gltf/quaternius_cc0/RobotExpressive_robot.glb", 43, 1},
    {"gltf/quaternius_cc0/Wizard.glb", 32, 1},
    {"gltf/raylib_cc0/girl.glb", 23, 1},
    {"gltf/raylib_cc0/greenman.glb", 12, 1},
    {"gltf/khronos_cesium/CesiumMan_embedded.gltf", 19, 2},
    {"gltf/khronos_cesium/RiggedFigure.glb", 19, 2},
    {"gltf/khronos_cesium/RiggedSimple_embedded.gltf", 2, 2},
    {"gltf/fox_bevy/Fox.glb", 24, 1},
    {"gltf/synthetic_skins/SimpleSkin_bevy.gltf", 2, 1},
    {"gltf/synthetic_skins/simple_skin_assimp.gltf", 2, 1},
};

Rig Load(const std::string& relative, RestSource rest = RestSource::kBind) {
  Rig rig;
  RigLoadOptions options;
  options.rest = rest;
  const Status s = LoadRig(SharedDataset(relative), options, &rig);
  EXPECT_TRUE(s.ok()) << s.message();
  return rig;
}

int Joint(const Rig& rig, const std::string& name) {
  const int j = rig.skeleton.Find(name);
  EXPECT_GE(j, 0) << name;
  return j;
}

// Upper-arm elevation above the horizontal plane in degrees (0 = T, -90 = arms down),
// from the rest world positions of the upper arm and the forearm.
double ArmElevationDeg(const Rig& rig, const std::string& upper, const std::string& lower, const Vec3& up) {
  const std::vector<Vec3> pos = RestWorldPositions(rig.skeleton);
  const Vec3 d = (pos[Joint(rig, lower)] - pos[Joint(rig, upper)]).normalized();
  return RadToDeg(std::asin(d.dot(up)));
}

TEST(RigGltf, EveryFileLoadsWithTheDocumentedJointCountAndOrder) {
  for (const GltfCase& c : kGltf) {
    SCOPED_TRACE(c.path);
    for (RestSource rest : {RestSource::kBind, RestSource::kNode}) {
      const Rig rig = Load(c.path, rest);
      const Skeleton& s = rig.skeleton;
      EXPECT_EQ(rig.format, "gltf");
      ASSERT_EQ(s.size(), c.skin_joints + c.ancestors);
      ASSERT_EQ(rig.gltf_node.size(), static_cast<size_t>(s.size()));
      ASSERT_EQ(rig.is_skin_joint.size(), static_cast<size_t>(s.size()));
      int joints = 0;
      std::set<int> nodes;
      for (int i = 0; i < s.size(); ++i) {
        EXPECT_LT(s.parents[i], i);
        joints += rig.is_skin_joint[i] ? 1 : 0;
        nodes.insert(rig.gltf_node[i]);
        // Ancestors of joints are never below a joint here, and joint 0 is a scene root.
        if (!rig.is_skin_joint[i]) {
          EXPECT_TRUE(s.parents[i] == kNoParent || !rig.is_skin_joint[s.parents[i]]) << s.names[i];
        }
        EXPECT_FALSE(s.names[i].empty());
      }
      EXPECT_EQ(s.parents[0], kNoParent);
      EXPECT_EQ(joints, c.skin_joints);
      EXPECT_EQ(nodes.size(), static_cast<size_t>(s.size()));  // each node once
      // The rigid skeleton reproduces the world positions of the full rest matrices.
      const std::vector<Vec3> pos = RestWorldPositions(s);
      for (int i = 0; i < s.size(); ++i) {
        const Vec3 expected = rig.gltf_rest_world_matrix[i].block<3, 1>(0, 3);
        EXPECT_LT((pos[i] - expected).norm(), 1e-6 * (1 + expected.norm())) << s.names[i];
      }
    }
  }
}

TEST(RigGltf, ChildrenFollowTheirParentDepthFirst) {
  // Depth-first: every joint's subtree is contiguous, i.e. between a joint and its
  // child, only descendants of the joint appear.
  for (const GltfCase& c : kGltf) {
    const Rig rig = Load(c.path);
    const Skeleton& s = rig.skeleton;
    for (int i = 1; i < s.size(); ++i) {
      const int p = s.parents[i];
      if (p == kNoParent) continue;
      for (int k = p + 1; k < i; ++k) {
        int a = k;
        while (a != kNoParent && a != p) a = s.parents[a];
        EXPECT_EQ(a, p) << c.path << ": " << s.names[k] << " sits between " << s.names[p] << " and " << s.names[i];
      }
    }
  }
}

TEST(RigGltf, NamesAndAncestors) {
  const Rig figure = Load("gltf/khronos_cesium/RiggedFigure.glb");
  EXPECT_EQ(figure.skeleton.names[0], "Z_UP");
  EXPECT_FALSE(figure.is_skin_joint[0]);
  EXPECT_EQ(figure.skeleton.names[1], "Armature");
  EXPECT_EQ(figure.skeleton.names[2], "torso_joint_1");
  EXPECT_TRUE(figure.is_skin_joint[2]);
  EXPECT_GE(figure.skeleton.Find("arm_joint_L_3"), 0);

  // CesiumMan's joints have no names: joint_<glTF node index>; its first joint is node 2.
  const Rig man = Load("gltf/khronos_cesium/CesiumMan_embedded.gltf");
  EXPECT_EQ(man.skeleton.names[0], "node_0");
  EXPECT_EQ(man.skeleton.names[2], "joint_2");
  for (int i = 0; i < man.skeleton.size(); ++i) {
    if (man.is_skin_joint[i]) {
      EXPECT_EQ(man.skeleton.names[i], "joint_" + std::to_string(man.gltf_node[i]));
    }
  }
}

TEST(RigGltf, BindAndNodeRestAgreeWhereTheFileSaysTheyAreTheSame) {
  // SOURCES.txt: RobotExpressive "node pose = bind pose"; CesiumMan "the same in node pose
  // and bind pose"; RiggedFigure's bind space is Z-up while the node world is Y-up, so
  // this also checks that inverse(IBM) is put in the skeleton root's parent space.
  for (const char* path : {"gltf/quaternius_cc0/RobotExpressive_robot.glb", "gltf/khronos_cesium/CesiumMan_embedded.gltf",
                           "gltf/khronos_cesium/RiggedFigure.glb", "gltf/fox_bevy/Fox.glb"}) {
    SCOPED_TRACE(path);
    const Rig bind = Load(path, RestSource::kBind);
    const Rig node = Load(path, RestSource::kNode);
    ASSERT_EQ(bind.skeleton.size(), node.skeleton.size());
    const std::vector<Transform> wb = RestWorld(bind.skeleton), wn = RestWorld(node.skeleton);
    double extent = 0;
    for (const Transform& t : wn) extent = std::max(extent, (t.translation - wn[0].translation).norm());
    for (int i = 0; i < bind.skeleton.size(); ++i) {
      EXPECT_LT((wb[i].translation - wn[i].translation).norm(), 1e-3 * extent) << bind.skeleton.names[i];
      EXPECT_QUAT_NEAR(wb[i].rotation, wn[i].rotation, DegToRad(0.5));
    }
  }
}

TEST(RigGltf, WizardBindIsTButNodePoseHasArmsDown) {
  const Rig bind = Load("gltf/quaternius_cc0/Wizard.glb", RestSource::kBind);
  const Rig node = Load("gltf/quaternius_cc0/Wizard.glb", RestSource::kNode);
  EXPECT_EQ(bind.rest, RestSource::kBind);
  EXPECT_EQ(node.rest, RestSource::kNode);
  const Vec3 up = Vec3::UnitY();
  // SOURCES.txt: bind pose T (0), node TRS about -61.
  for (const char* side : {"L", "R"}) {
    const std::string upper = std::string("UpperArm.") + side, lower = std::string("LowerArm.") + side;
    EXPECT_NEAR(ArmElevationDeg(bind, upper, lower, up), 0.0, 10.0) << side;
    EXPECT_NEAR(ArmElevationDeg(node, upper, lower, up), -61.0, 10.0) << side;
  }
  // The upper arm's rest world rotation differs by tens of degrees between the two.
  const int arm = Joint(bind, "UpperArm.L");
  const double angle = RadToDeg(AngleBetween(RestWorld(bind.skeleton)[arm].rotation, RestWorld(node.skeleton)[arm].rotation));
  EXPECT_GT(angle, 30.0);
  EXPECT_LT(angle, 120.0);
}

TEST(RigGltf, GirlBindIsAnAPose) {
  // SOURCES.txt: bind -54, node about -22 to -30.
  const Rig bind = Load("gltf/raylib_cc0/girl.glb", RestSource::kBind);
  const Rig node = Load("gltf/raylib_cc0/girl.glb", RestSource::kNode);
  EXPECT_NEAR(ArmElevationDeg(bind, "UpperArm.L", "LowerArm.L", Vec3::UnitY()), -54.0, 8.0);
  const double node_elev = ArmElevationDeg(node, "UpperArm.L", "LowerArm.L", Vec3::UnitY());
  EXPECT_GT(node_elev, -36.0);
  EXPECT_LT(node_elev, -16.0);
}

TEST(RigGltf, UpAxisOfEveryHumanoidIsY) {
  // Every glTF scene is Y-up (CesiumMan and RiggedFigure turn their Z-up skeleton with
  // the root matrix), so `auto` must pick the identity C.
  for (const char* path : {"gltf/quaternius_cc0/RobotExpressive_robot.glb", "gltf/quaternius_cc0/Wizard.glb",
                           "gltf/raylib_cc0/girl.glb", "gltf/raylib_cc0/greenman.glb",
                           "gltf/khronos_cesium/CesiumMan_embedded.gltf", "gltf/khronos_cesium/RiggedFigure.glb"}) {
    for (RestSource rest : {RestSource::kBind, RestSource::kNode}) {
      const Rig rig = Load(path, rest);
      std::string reason;
      EXPECT_EQ(GuessUpAxis(rig.skeleton, &reason), Vec3::UnitY()) << path << ": " << reason;
      EXPECT_EQ(GuessTargetFromSourceAxes(rig), Mat3::Identity()) << path;
    }
  }
}

TEST(RigBvh, EveryBvhLoadsAsARigWithIdentityRestRotations) {
  const std::vector<std::string> files = testing::AllSharedBvhFiles();
  ASSERT_GE(files.size(), 10u);
  for (const std::string& path : files) {
    Rig rig;
    const Status s = LoadRig(path, RigLoadOptions{}, &rig);
    ASSERT_TRUE(s.ok()) << s.message();
    RawBvh bvh;
    ASSERT_TRUE(ReadBvhFile(path, BvhReadOptions{}, &bvh).ok());
    EXPECT_EQ(rig.format, "bvh");
    ASSERT_EQ(rig.skeleton.size(), bvh.num_joints());
    for (int i = 0; i < rig.skeleton.size(); ++i) {
      EXPECT_EQ(rig.skeleton.names[i], bvh.joints[i].name);
      EXPECT_EQ(rig.skeleton.parents[i], bvh.joints[i].parent);
      EXPECT_QUAT_NEAR(rig.skeleton.rest_local[i].rotation, Quat::Identity(), 1e-12);
      EXPECT_LT((rig.skeleton.rest_local[i].translation - bvh.joints[i].offset).norm(), 1e-12);
    }
  }
}

TEST(RigBvh, UpAxisOfBvhSkeletons) {
  // SOURCES.txt: CMU files are Y-up; tpose_default163 and walk1_mhx_dummy are Z-up;
  // mh-rigging351-benchmark1 is the same names on a Y-up zero pose.
  struct Case {
    const char* path;
    Vec3 up;
  };
  const Case cases[] = {
      {"bvh/assimp_cmu/01_01.bvh", Vec3::UnitY()},
      {"bvh/biovision_classic/example1.bvh", Vec3::UnitY()},
      {"bvh/makehuman_rigs/tpose_default163.bvh", Vec3::UnitZ()},
      {"bvh/makehuman_rigs/walk1_mhx_dummy.bvh", Vec3::UnitZ()},
      {"bvh/makehuman_rigs/mh-rigging351-benchmark1.bvh", Vec3::UnitY()},
  };
  for (const Case& c : cases) {
    Rig rig;
    ASSERT_TRUE(LoadRig(SharedDataset(c.path), RigLoadOptions{}, &rig).ok());
    std::string reason;
    EXPECT_EQ(GuessUpAxis(rig.skeleton, &reason), c.up) << c.path << ": " << reason;
    // A Z-up BVH is no Torque shape: C is the inverse of the turn --source-up z reads such a
    // file with (facing kept on a round trip), not Torque's.
    const Mat3 expected_c = c.up.z() > 0.5 ? Mat3(YUpFromZUp().transpose()) : Mat3::Identity();
    EXPECT_EQ(GuessTargetFromSourceAxes(rig), expected_c) << c.path;
  }
}

TEST(RigMeasure, LegLengthScalesWithTheSkeletonAndIsPlausible) {
  for (const char* path : {"bvh/assimp_cmu/01_01.bvh", "gltf/quaternius_cc0/Wizard.glb", "gltf/raylib_cc0/girl.glb",
                           "gltf/khronos_cesium/CesiumMan_embedded.gltf"}) {
    Rig rig;
    ASSERT_TRUE(LoadRig(SharedDataset(path), RigLoadOptions{}, &rig).ok());
    const Vec3 up = GuessUpAxis(rig.skeleton);
    const double leg = EstimateLegLength(rig.skeleton, up);
    // Plausible: between a quarter and the whole of the rig's vertical extent.
    double lo = 1e300, hi = -1e300;
    for (const Vec3& p : RestWorldPositions(rig.skeleton)) {
      lo = std::min(lo, p.dot(up));
      hi = std::max(hi, p.dot(up));
    }
    EXPECT_GT(leg, 0.25 * (hi - lo)) << path;
    EXPECT_LT(leg, 1.0 * (hi - lo)) << path;
    Skeleton scaled = rig.skeleton;
    for (Transform& t : scaled.rest_local) t.translation *= 2.5;
    for (auto& sites : scaled.end_sites) for (Vec3& e : sites) e *= 2.5;
    EXPECT_NEAR(EstimateLegLength(scaled, up), 2.5 * leg, 1e-9 * leg) << path;
  }
}

TEST(RigErrors, BadInputsNameTheFile) {
  Rig rig;
  Status s = LoadRig("/nonexistent/rig.glb", RigLoadOptions{}, &rig);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("/nonexistent/rig.glb"), std::string::npos);

  s = LoadRig("/nonexistent/rig.xyz", RigLoadOptions{}, &rig);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("unknown rig format '.xyz'; expected .bvh, .gltf, .glb, .vrm, .dts, or through Assimp"), std::string::npos)
      << s.message();
  // A format read through Assimp that is not there: the file named, nothing else tried.
  s = LoadRig("/nonexistent/rig.fbx", RigLoadOptions{}, &rig);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("/nonexistent/rig.fbx"), std::string::npos) << s.message();

  testing::TempDir dir;
  testing::WriteFile(dir.File("junk.glb"), "this is not a glb");
  s = LoadRig(dir.File("junk.glb"), RigLoadOptions{}, &rig);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("junk.glb"), std::string::npos);

  testing::WriteFile(dir.File("noskin.gltf"), R"({"asset":{"version":"2.0"},"nodes":[{"name":"a"}],"scenes":[{"nodes":[0]}]})");
  s = LoadRig(dir.File("noskin.gltf"), RigLoadOptions{}, &rig);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("no skin"), std::string::npos) << s.message();

  RigLoadOptions options;
  options.skin = 3;
  s = LoadRig(SharedDataset("gltf/raylib_cc0/girl.glb"), options, &rig);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("--skin 3 does not exist"), std::string::npos) << s.message();
}

TEST(RigGltf, LargestSkinByDefaultSkinNToChooseNodeRestWithoutIbms) {
  // Two skins written by hand: skin 0 = {c}, skin 1 = {a, b}; no inverseBindMatrices, so
  // the rest falls back to the node TRS with a warning.
  testing::TempDir dir;
  testing::WriteFile(dir.File("two.gltf"), R"({"asset":{"version":"2.0"},"scenes":[{"nodes":[0]}],
    "nodes":[{"name":"root","children":[1,3]},{"name":"a","children":[2],"translation":[0,1,0]},
             {"name":"b","translation":[0,2,0],"rotation":[0,0,0.7071067811865476,0.7071067811865476]},
             {"name":"c","translation":[1,0,0]}],
    "skins":[{"joints":[3]},{"joints":[1,2]}]})");
  Rig rig;
  Status s = LoadRig(dir.File("two.gltf"), RigLoadOptions{}, &rig);
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_EQ(rig.skin, 1);
  ASSERT_EQ(rig.skeleton.names, (std::vector<std::string>{"root", "a", "b"}));
  EXPECT_EQ(rig.rest, RestSource::kNode);
  EXPECT_FALSE(rig.warnings.empty());
  EXPECT_LT((RestWorldPositions(rig.skeleton)[2] - Vec3(0, 3, 0)).norm(), 1e-12);  // (0,1,0) + (0,2,0)
  EXPECT_QUAT_NEAR(rig.skeleton.rest_local[2].rotation, RotZ(DegToRad(90)), 1e-12);
  RigLoadOptions options;
  options.skin = 0;
  ASSERT_TRUE(LoadRig(dir.File("two.gltf"), options, &rig).ok());
  EXPECT_EQ(rig.skin, 0);
  ASSERT_EQ(rig.skeleton.names, (std::vector<std::string>{"root", "c"}));
  EXPECT_EQ(rig.gltf_node, (std::vector<int>{0, 3}));
  EXPECT_EQ(rig.is_skin_joint, (std::vector<bool>{false, true}));
}

TEST(QuatIo, RoundTripsAndOrder) {
  const Quat q = Quat(0.5, 0.1, -0.7, 0.3).normalized();  // (w, x, y, z)
  const auto xyzw = QuatToXyzw(q);
  EXPECT_EQ(xyzw[0], q.x());
  EXPECT_EQ(xyzw[3], q.w());
  EXPECT_EQ(QuatFromXyzw(xyzw).coeffs(), q.coeffs());
  EXPECT_EQ(QuatFromWxyz(QuatToWxyz(q)).coeffs(), q.coeffs());
  // A 90 degree turn about +Z written by hand in glTF order: [0, 0, sin45, cos45].
  const Quat z90 = QuatFromXyzw(0, 0, std::sqrt(0.5), std::sqrt(0.5));
  EXPECT_LT((z90 * Vec3::UnitX() - Vec3::UnitY()).norm(), 1e-12);
}

}  // namespace
}  // namespace bvhfit
