// cfg/limb_error.h on hand-made skeletons whose answers are worked out by hand.
#include <cmath>
#include <vector>

#include <gtest/gtest.h>

#include "cfg/limb_error.h"
#include "src/skeleton.h"

namespace bvhfit {
namespace {

Transform At(double x, double y, double z) { return Transform{Quat::Identity(), Vec3(x, y, z)}; }

CfgLine Line(int source, int target) {
  CfgLine line;
  line.source = source;
  line.target = target;
  return line;
}

// Target: 0 hips, 1 spine (unmapped helper), 2 chest, 3 left leg, 4 right leg.
Skeleton Target() {
  Skeleton s;
  s.Add("hips", kNoParent, At(0, 1, 0));
  s.Add("spine", 0, At(0, 0.2, 0));
  s.Add("chest", 1, At(0, 0.2, 0));
  s.Add("lleg", 0, At(0.1, -0.5, 0));
  s.Add("rleg", 0, At(-0.1, -0.5, 0));
  return s;
}

TEST(LimbError, LimbsSkipUnmappedNodesAndListEveryChild) {
  Cfg cfg;
  cfg.lines = {Line(0, 0), Line(1, 2), Line(2, 3), Line(3, 4)};
  const std::vector<CfgLimb> limbs = CfgLimbs(cfg, Target());
  // hips -> chest (through the unmapped spine), hips -> lleg, hips -> rleg; leaves have none.
  ASSERT_EQ(limbs.size(), 3u);
  EXPECT_EQ(limbs[0].target_from, 0);
  EXPECT_EQ(limbs[0].target_to, 2);
  EXPECT_EQ(limbs[0].source_to, 1);
  EXPECT_EQ(limbs[1].target_to, 3);
  EXPECT_EQ(limbs[2].target_to, 4);
  for (const CfgLimb& l : limbs) EXPECT_EQ(l.line, 0);
}

TEST(LimbError, AnglesByHandWithAxisChange) {
  Cfg cfg;
  cfg.lines = {Line(0, 0), Line(1, 2), Line(2, 3), Line(3, 4)};
  const Skeleton target = Target();
  // Target world positions (Z-up): chest straight above the hips, legs straight down.
  std::vector<Transform> t(5);
  t[0] = At(0, 0, 1);
  t[1] = At(0, 0, 1.2);
  t[2] = At(0, 0, 1.4);
  t[3] = At(0, 0, 0.5);
  t[4] = At(0, 0, 0.5);
  // Source (Y-up, Torque's C maps y to z): chest above the hips; the left leg straight down;
  // the right leg tilted 60 degrees from straight down: direction (sin 60, -cos 60, 0).
  std::vector<Transform> s(4);
  s[0] = At(0, 10, 0);
  s[1] = At(0, 15, 0);
  s[2] = At(0, 5, 0);
  s[3] = At(5 * std::sin(DegToRad(60)), 10 - 5 * std::cos(DegToRad(60)), 0);
  const std::vector<double> e = PerLineLimbErrorDeg(cfg, target, TorqueZUpFromYUp(), s, t);
  ASSERT_EQ(e.size(), 4u);
  // Hips line: mean of its three limbs = (0 + 0 + 60) / 3 = 20 degrees.
  EXPECT_NEAR(e[0], 20.0, 1e-9);
  for (int i = 1; i < 4; ++i) EXPECT_TRUE(std::isnan(e[i])) << "leaf line " << i;
  EXPECT_NEAR(MeanFiniteDeg(e), 20.0, 1e-9);

  // Without the axis change the source's up (y) is the target's y, perpendicular to the
  // target's up (z): the chest and left leg limbs are 90 degrees off. The right leg's
  // direction (sin 60, -cos 60, 0) against (0, 0, -1) is also 90 degrees.
  const std::vector<double> no_c = PerLineLimbErrorDeg(cfg, target, Mat3::Identity(), s, t);
  EXPECT_NEAR(no_c[0], 90.0, 1e-9);
}

TEST(LimbError, ZeroLengthSegmentsAreSkippedNotCountedAsPerfect) {
  // Source joint 1 sits on joint 0 (CMU's zero-OFFSET LHipJoint); the limb has no direction.
  Cfg cfg;
  cfg.lines = {Line(0, 0), Line(1, 3)};
  const Skeleton target = Target();
  std::vector<Transform> t(5, At(0, 0, 0));
  t[0] = At(0, 1, 0);
  t[3] = At(0.1, 0.5, 0);
  std::vector<Transform> s = {At(0, 1, 0), At(0, 1, 0)};
  std::vector<double> e = PerLineLimbErrorDeg(cfg, target, Mat3::Identity(), s, t);
  EXPECT_TRUE(std::isnan(e[0]));
  EXPECT_TRUE(std::isnan(MeanFiniteDeg(e)));
  // Give it a length: now the angle between (0.1,-0.5,0) and (0,-1,0) is atan(0.1/0.5).
  s[1] = At(0, 0, 0);
  e = PerLineLimbErrorDeg(cfg, target, Mat3::Identity(), s, t);
  EXPECT_NEAR(e[0], RadToDeg(std::atan(0.2)), 1e-9);
}

TEST(LimbError, OutOfRangeIndicesAreIgnored) {
  Cfg cfg;
  cfg.lines = {Line(0, 0), Line(7, 3), Line(1, 99)};
  const Skeleton target = Target();
  const std::vector<Transform> t(5, At(0, 0, 0)), s(2, At(0, 0, 0));
  EXPECT_EQ(CfgLimbs(cfg, target).size(), 1u);  // 0 -> 3 (line 2's target does not exist)
  const std::vector<double> e = PerLineLimbErrorDeg(cfg, target, Mat3::Identity(), s, t);
  ASSERT_EQ(e.size(), 3u);
  for (double v : e) EXPECT_TRUE(std::isnan(v));  // source 7 is out of range: no limb measured
}

}  // namespace
}  // namespace bvhfit
