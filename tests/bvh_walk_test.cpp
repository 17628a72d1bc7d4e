// The shipped datasets/walk_cmu31.bvh: CMU 01_01's names and hierarchy, a T zero pose, and
// a plausible walk (arms down, feet reaching the ground, moving forward, head up).
#include <cmath>
#include <cstdlib>
#include <string>

#include <gtest/gtest.h>

#include "src/bvh.h"
#include "tests/test_util.h"

namespace bvhfit {
namespace {

int Find(const RawBvh& bvh, const std::string& name) {
  for (int i = 0; i < bvh.num_joints(); ++i) {
    if (bvh.joints[i].name == name) return i;
  }
  ADD_FAILURE() << "no joint " << name;
  return 0;
}

double ElevationDeg(const Vec3& d) { return RadToDeg(std::asin(d.normalized().y())); }

class Walk : public ::testing::Test {
 protected:
  void SetUp() override {
    const Status s = ReadBvhFile(testing::SourcePath("datasets/walk_cmu31.bvh"), {}, &walk_);
    ASSERT_TRUE(s) << s.message();
  }
  RawBvh walk_;
};

TEST_F(Walk, HasCmuNamesAndHierarchy) {
  RawBvh cmu;
  ASSERT_TRUE(ReadBvhFile(testing::SharedDataset("bvh/assimp_cmu/01_01.bvh"), {}, &cmu));
  ASSERT_EQ(walk_.num_joints(), 31);
  ASSERT_EQ(cmu.num_joints(), 31);
  int end_sites = 0;
  for (int i = 0; i < 31; ++i) {
    EXPECT_EQ(walk_.joints[i].name, cmu.joints[i].name);
    EXPECT_EQ(walk_.joints[i].parent, cmu.joints[i].parent) << walk_.joints[i].name;
    EXPECT_EQ(walk_.joints[i].end_sites.size(), cmu.joints[i].end_sites.size()) << walk_.joints[i].name;
    end_sites += static_cast<int>(walk_.joints[i].end_sites.size());
  }
  EXPECT_EQ(end_sites, 7);
  EXPECT_NEAR(walk_.num_frames * walk_.frame_time_s, 2.0, 0.05);
  EXPECT_LT(testing::ReadFile(testing::SourcePath("datasets/walk_cmu31.bvh")).size(), 100000u);
}

TEST_F(Walk, ZeroPoseIsATPose) {
  const std::vector<Vec3> rest = RestWorldPositions(BvhSkeleton(walk_));
  for (const char* side : {"Left", "Right"}) {
    const std::string s = side;
    EXPECT_NEAR(ElevationDeg(rest[Find(walk_, s + "ForeArm")] - rest[Find(walk_, s + "Arm")]), 0.0, 5.0) << s;
    EXPECT_NEAR(ElevationDeg(rest[Find(walk_, s + "Foot")] - rest[Find(walk_, s + "UpLeg")]), -90.0, 5.0) << s;
  }
  EXPECT_GT(rest[Find(walk_, "LeftArm")].x(), 0.0);  // left is +X
}

TEST_F(Walk, EveryFrameLooksLikeAWalk) {
  std::vector<Transform> world;
  double previous_z = -1e9, lowest_foot = 1e9, highest_lowest = -1e9;
  double left_min = 1e9, left_max = -1e9;
  const int hips = Find(walk_, "Hips"), head = Find(walk_, "Head");
  const int left_toe = Find(walk_, "LeftToeBase"), right_toe = Find(walk_, "RightToeBase");
  for (std::int64_t f = 0; f < walk_.num_frames; ++f) {
    BvhFrameWorld(walk_, f, &world);
    EXPECT_GT(world[hips].translation.z(), previous_z);
    previous_z = world[hips].translation.z();
    EXPECT_GT(world[head].translation.y(), world[hips].translation.y() + 5.0);
    for (const char* side : {"Left", "Right"}) {
      const std::string s = side;
      EXPECT_LT(ElevationDeg(world[Find(walk_, s + "ForeArm")].translation - world[Find(walk_, s + "Arm")].translation),
                -60.0)
          << "frame " << f;
    }
    const double lowest = std::min(world[left_toe].translation.y(), world[right_toe].translation.y());
    lowest_foot = std::min(lowest_foot, lowest);
    highest_lowest = std::max(highest_lowest, lowest);
    const double stride = world[left_toe].translation.z() - world[hips].translation.z();
    left_min = std::min(left_min, stride);
    left_max = std::max(left_max, stride);
  }
  // Some foot is always near the ground (y = 0) and never far below it.
  EXPECT_GT(lowest_foot, -1.5);
  EXPECT_LT(highest_lowest, 1.5);
  // The left foot passes from in front of the hips to behind them.
  EXPECT_GT(left_max, 3.0);
  EXPECT_LT(left_min, -3.0);
}

}  // namespace
}  // namespace bvhfit
