// `--source-pose auto`: a zero pose that is not a standing figure (Bandai: every bone
// along local X) must be noticed and a frame used instead; a standing zero pose is kept.
#include "heuristics/mapping.h"
#include "solver/solve.h"
#include "src/bvh.h"
#include "tests/solver_rigs.h"
#include "tests/test_util.h"

namespace bvhfit {
namespace {

// The source's roles by mapping it onto itself (the heuristics' own roles).
Mapping SelfMapping(const RawBvh& bvh) {
  Mapping m;
  const Skeleton s = BvhSkeleton(bvh);
  EXPECT_TRUE(MapSkeletons(s, s, MapOptions{}, &m).ok());
  return m;
}

// A tiny figure whose zero pose lies along +X (head at +X, feet at -X, like Bandai's),
// and whose frame 0 turns the root by +90 degrees about Z: X -> Y, so the head goes up
// and the feet down: standing. Frame 1 turns it upside down (-90).
RawBvh LyingFigure() {
  RawBvh b;
  testing::AddBvhJoints({{"Hips", -1, {0, 0, 0}}, {"Spine", 0, {10, 0, 0}}, {"Head", 1, {10, 0, 0}},
                         {"UpperLeg_L", 0, {0, 0, 3}}, {"Foot_L", 3, {-20, 0, 0}}, {"UpperLeg_R", 0, {0, 0, -3}},
                         {"Foot_R", 5, {-20, 0, 0}}},
                        /*root_positions=*/false, &b);
  b.num_frames = 2;
  b.frame_time_s = 1.0 / 30;
  b.values.assign(2 * b.num_columns, 0.0);
  b.Row(0)[0] = 90.0;   // Zrotation of the root, frame 0
  b.Row(1)[0] = -90.0;  // frame 1: head down
  return b;
}

Mapping LyingFigureRoles() {
  Mapping m;
  const char* roles[] = {"Hips", "Spine", "Head", "LeftUpperLeg", "LeftFoot", "RightUpperLeg", "RightFoot"};
  for (int i = 0; i < 7; ++i) m.pairs.push_back(BonePair{i, i, roles[i], 1.0, "test"});
  return m;
}

TEST(SourcePoseAuto, LyingZeroPoseUsesTheFirstStandingFrame) {
  const RawBvh b = LyingFigure();
  const Mapping m = LyingFigureRoles();
  std::string why;
  EXPECT_FALSE(IsStandingFigure(SourceWorldPose(b, -1, Mat3::Identity()).world_position, m, &why));
  EXPECT_TRUE(IsStandingFigure(SourceWorldPose(b, 0, Mat3::Identity()).world_position, m, &why)) << why;
  EXPECT_FALSE(IsStandingFigure(SourceWorldPose(b, 1, Mat3::Identity()).world_position, m, &why));
  EXPECT_EQ(ChooseReferenceFrame(b, m, &why), 0);
  EXPECT_NE(why.find("not a standing figure"), std::string::npos) << why;
  EXPECT_NE(why.find("frame 0"), std::string::npos) << why;
}

TEST(SourcePoseAuto, LopsidedLegsAreNotStanding) {
  RawBvh b = LyingFigure();
  b.Row(0)[0] = 90.0;
  b.joints[4].offset = Vec3(-8, 0, 0);  // the left leg much shorter than the right
  std::string why;
  EXPECT_FALSE(IsStandingFigure(SourceWorldPose(b, 0, Mat3::Identity()).world_position, LyingFigureRoles(), &why));
  EXPECT_NE(why.find("symmetric"), std::string::npos) << why;
}

// Every Bandai file: the zero pose is not standing, a frame is used, and the report
// says so. Standing zero poses (CMU T-pose, Biovision arms down) keep the zero pose.
TEST(SourcePoseAuto, RealFiles) {
  int bandai = 0;
  for (const std::string& path : testing::AllSharedBvhFiles()) {
    const bool is_bandai = path.find("bandai_namco") != std::string::npos;
    const bool is_standing = path.find("01_01.bvh") != std::string::npos ||
                             path.find("10_01_cmu_biovision") != std::string::npos ||
                             path.find("example1.bvh") != std::string::npos;
    if (!is_bandai && !is_standing) continue;
    RawBvh bvh;
    ASSERT_TRUE(ReadBvhFile(path, BvhReadOptions{}, &bvh).ok()) << path;
    const Mapping m = SelfMapping(bvh);
    std::string why;
    const std::int64_t frame = ChooseReferenceFrame(bvh, m, &why);
    if (is_bandai) {
      ++bandai;
      EXPECT_GE(frame, 0) << path << ": " << why;
      EXPECT_NE(why.find("not a standing figure"), std::string::npos) << why;
      // And SolveCfg reports the frame it used (solving the file onto itself).
      Rig self;
      self.path = path;
      self.format = "bvh";
      self.skeleton = BvhSkeleton(bvh);
      SolveOptions options;
      options.source_pose = SourcePoseKind::kAuto;
      Cfg cfg;
      SolveReport report;
      ASSERT_TRUE(SolveCfg(bvh, self, m, options, &cfg, &report).ok());
      EXPECT_NE(report.source_pose_used.find("frame:"), std::string::npos) << report.source_pose_used;
    } else {
      EXPECT_EQ(frame, -1) << path << ": " << why;
    }
  }
  EXPECT_EQ(bandai, 5) << "expected the five Bandai files in ../shared/datasets/bvh/bandai_namco";
}

}  // namespace
}  // namespace bvhfit
