// The rest-pose measures behind `--target-up auto`, `--scale auto` and `--floor source`
// (src/rig_measure.h) on classes of bodies: humanoids, quadrupeds, spread legs, and on
// the shared rigs that belong to those classes.
#include <cmath>

#include <gtest/gtest.h>

#include "src/rig.h"
#include "src/rig_measure.h"
#include "tests/real_data.h"
#include "tests/test_util.h"

namespace bvhfit {
namespace {

using testing::SharedDataset;

Transform At(double x, double y, double z) {
  Transform t;
  t.translation = Vec3(x, y, z);
  return t;
}

// A four-legged body in a Y-up world: hips at height 4, a level spine running 6 ahead
// along +Z to a neck and head a little higher, a tail behind, front and hind legs
// hanging 4 down. `turn` takes it into another world (a Z-up one: +Y -> +Z).
Skeleton Quadruped(const Quat& turn = Quat::Identity()) {
  Skeleton s;
  const int hips = s.Add("pelvis", kNoParent, Transform{turn, turn * Vec3(0, 4, 0)});
  const int spine = s.Add("spine", hips, At(0, 0.2, 3));
  const int chest = s.Add("chest", spine, At(0, 0, 3));
  const int neck = s.Add("neck", chest, At(0, 1, 1));
  s.Add("head", neck, At(0, 0.5, 1));
  for (double side : {-1.0, 1.0}) {
    const int shoulder = s.Add("front_upper", chest, At(side, -0.5, 0));
    const int elbow = s.Add("front_lower", shoulder, At(0, -1.7, 0));
    s.Add("front_paw", elbow, At(0, -1.8, 0.2));
  }
  const int tail = s.Add("tail1", hips, At(0, 0.5, -1));
  s.Add("tail2", tail, At(0, -1, -2));
  for (double side : {-1.0, 1.0}) {
    const int thigh = s.Add("hind_upper", hips, At(side, 0, -0.3));
    const int knee = s.Add("hind_lower", thigh, At(0, -2, 0.3));
    s.Add("hind_paw", knee, At(0, -2, -0.4));
  }
  return s;
}

// A standing humanoid whose legs point 150 degrees apart at rest (greenman's layout): the
// legs say nothing about up, the upper body does.
Skeleton SpreadLegs() {
  Skeleton s;
  const int hips = s.Add("hips", kNoParent, At(0, 1, 0));
  const int chest = s.Add("chest", hips, At(0, 0.6, 0));
  s.Add("head", chest, At(0, 1, 0));
  for (double side : {-1.0, 1.0}) {
    const int thigh = s.Add("thigh", hips, At(0, 0, 0));
    s.Add("shin", thigh, At(side * 0.5, 0.13, 0));
  }
  return s;
}

// A standing humanoid whose root bone's node sits `behind` away from where its spine and
// both legs start (a Blender bone's node is at its head, its children at its tail), with
// legs of 0.5 + 0.5 + a 0.1 foot drop.
Skeleton RootBoneBehind(double behind) {
  Skeleton s;
  const int root = s.Add("root", kNoParent, At(0, 1.1, -behind));
  const int spine = s.Add("spine", root, At(0, 0, behind));
  s.Add("head", spine, At(0, 0.8, 0));
  for (double side : {-1.0, 1.0}) {
    const int thigh = s.Add("thigh", root, At(0, 0, behind));
    const int knee = s.Add("knee", thigh, At(side * 0.1, -0.5, 0));
    const int ankle = s.Add("ankle", knee, At(0, -0.5, 0));
    s.Add("toe", ankle, At(0, -0.1, 0.1));
  }
  return s;
}

TEST(RigMeasureLeg, ARootBonesLengthIsNotPartOfTheLeg) {
  // Before: greenman's 'root' (0.88 behind the body) counted into its leg, 1.43 instead of
  // 0.54, and `--scale auto` came out 2.6x too large.
  const double leg = EstimateLegLength(RootBoneBehind(0.0), Vec3::UnitY());
  EXPECT_NEAR(EstimateLegLength(RootBoneBehind(0.9), Vec3::UnitY()), leg, 1e-9);
  EXPECT_NEAR(leg, 0.1 + 0.5 + 0.5 + 0.1 * std::sqrt(2.0), 0.1);
  Rig greenman;
  ASSERT_TRUE(LoadRig(SharedDataset("gltf/raylib_cc0/greenman.glb"), RigLoadOptions{}, &greenman).ok());
  const std::vector<Vec3> pos = RestWorldPositions(greenman.skeleton);
  const double hip_to_leg = (pos[greenman.skeleton.Find("leg_L")] - pos[greenman.skeleton.Find("hip_L")]).norm();
  EXPECT_NEAR(EstimateLegLength(greenman.skeleton, GuessUpAxis(greenman.skeleton)), hip_to_leg, 1e-6 * hip_to_leg);
}

TEST(RigMeasureUp, AQuadrupedsLegsSayWhereUpIs) {
  // The spine runs level, so its upper body lies ahead of the legs (+Z), not above them:
  // before the legs were asked, `auto` called such a Y-up rig Z-up and turned the whole
  // motion a quarter turn (Fox: every three.js segment 88 degrees off, bvhfit said 0).
  std::string reason;
  EXPECT_EQ(GuessUpAxis(Quadruped(), &reason), Vec3::UnitY()) << reason;
  EXPECT_NE(reason.find("legs"), std::string::npos) << reason;
  Rig rig;
  rig.skeleton = Quadruped();
  EXPECT_EQ(GuessTargetFromSourceAxes(rig), Mat3::Identity());
  // The same body in a Z-up world is Z-up.
  const Quat y_to_z(Eigen::AngleAxisd(DegToRad(90.0), Vec3::UnitX()));
  EXPECT_EQ(GuessUpAxis(Quadruped(y_to_z), &reason), Vec3::UnitZ()) << reason;
  rig.skeleton = Quadruped(y_to_z);
  EXPECT_EQ(GuessTargetFromSourceAxes(rig), TorqueZUpFromYUp());
  rig.format = "bvh";  // a Z-up BVH: the inverse of the turn --source-up reads it back with
  EXPECT_EQ(GuessTargetFromSourceAxes(rig), Mat3(YUpFromZUp().transpose()));
}

TEST(RigMeasureUp, LegsSpreadApartLeaveUpToTheUpperBody) {
  std::string reason;
  EXPECT_EQ(GuessUpAxis(SpreadLegs(), &reason), Vec3::UnitY()) << reason;
  EXPECT_NE(reason.find("upper body"), std::string::npos) << reason;
}

TEST(RigMeasureUp, TheFoxIsYUpLikeEveryGltfScene) {
  // Fox.glb's spine runs along +Z in its Y-up scene, its legs hang along -Y.
  Rig fox;
  ASSERT_TRUE(LoadRig(SharedDataset(testing::data::kFox), RigLoadOptions{}, &fox).ok());
  std::string reason;
  EXPECT_EQ(GuessUpAxis(fox.skeleton, &reason), Vec3::UnitY()) << reason;
  EXPECT_EQ(GuessTargetFromSourceAxes(fox), Mat3::Identity());
  // The leg is measured along that up: hips to paw, not hips to the tail's tip.
  const double leg = EstimateLegLength(fox.skeleton, GuessUpAxis(fox.skeleton));
  const std::vector<Vec3> pos = RestWorldPositions(fox.skeleton);
  const double hips_height = pos[fox.skeleton.Find("b_Hip_01")].y() - pos[fox.skeleton.Find("b_LeftFoot02_018")].y();
  EXPECT_GT(leg, 0.9 * hips_height);
  EXPECT_LT(leg, 1.3 * hips_height);
}

}  // namespace
}  // namespace bvhfit
