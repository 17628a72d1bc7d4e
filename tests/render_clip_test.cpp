// Pictures of real clips: CMU 01_01 onto its own skeleton with an identity cfg (the target
// must be drawn exactly where the source is, with zero limb error) and onto RobotExpressive
// with a solved cfg (the target stays upright: head above feet in every drawn frame).
#include <cmath>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "cfg/limb_error.h"
#include "heuristics/mapping.h"
#include "solver/solve.h"
#include "src/rig_measure.h"
#include "tests/render_test_util.h"
#include "tests/test_util.h"
#include "tools/render/render.h"

namespace bvhfit::render {
namespace {

using bvhfit::testing::SharedDataset;

const char kCmu[] = "bvh/assimp_cmu/01_01.bvh";
const char kRobot[] = "gltf/quaternius_cc0/RobotExpressive_robot.glb";

// Line i drives node i with every Euler zero: P = F = I, and a BVH rig's rest rotations are
// identity (D = I), so the target's local rotation is the source's own, R = Rbvh.
Cfg IdentityCfg(int joints) {
  Cfg cfg;
  cfg.comment = "# identity";
  for (int i = 0; i < joints; ++i) {
    CfgLine line;
    line.source = i;
    line.target = i;
    cfg.lines.push_back(line);
  }
  return cfg;
}

TEST(RenderClip, IdentityCfgDrawsTheTargetOnTopOfTheSource) {
  RawBvh source;
  ASSERT_TRUE(ReadBvhFile(SharedDataset(kCmu), BvhReadOptions{}, &source).ok());
  Rig self;
  ASSERT_TRUE(LoadRig(SharedDataset(kCmu), RigLoadOptions{}, &self).ok());
  const Cfg cfg = IdentityCfg(source.num_joints());
  PictureOptions options;
  options.source_name = "01_01.bvh";
  ASSERT_TRUE(ParseFrameSelection("0:2752:250", &options.frames).ok());  // 12 frames
  Scene scene;
  const Status built = BuildRetargetScene(source, self, cfg, ApplyOptions{}, options, &scene);
  ASSERT_TRUE(built.ok()) << built.message();
  ASSERT_EQ(scene.frame_numbers.size(), 12u);
  for (double e : scene.error_deg) EXPECT_NEAR(e, 0.0, 1e-6);

  options.render.width_px = 1600;
  options.render.height_px = 500;
  std::string png;
  DrawnGeometry geometry;
  ASSERT_TRUE(RenderPngToBytes(scene, options.render, &png, &geometry).ok());
  Image image;
  ASSERT_TRUE(DecodePng(png, &image));
  EXPECT_EQ(image.width, 1600);
  EXPECT_EQ(image.height, 500);
  const double row_offset = geometry.tracks[1].y0 - geometry.tracks[0].y0;
  for (size_t f = 0; f < 12; ++f) {
    for (int j = 0; j < source.num_joints(); ++j) {
      const Eigen::Vector2d a = geometry.tracks[0].joint_px[f][j], b = geometry.tracks[1].joint_px[f][j];
      EXPECT_NEAR(a.x(), b.x(), 1e-3) << "frame " << scene.frame_numbers[f] << " joint " << j;
      EXPECT_NEAR(a.y() + row_offset, b.y(), 1e-3) << "frame " << scene.frame_numbers[f] << " joint " << j;
    }
  }
  for (int row = 0; row < 2; ++row) {
    EXPECT_GT(CountColour(image, geometry.tracks[row], kLeftColour), 100) << "row " << row;
    EXPECT_GT(CountColour(image, geometry.tracks[row], kRightColour), 100) << "row " << row;
  }
}

TEST(RenderClip, CmuOntoRobotExpressiveStaysUpright) {
  RawBvh source;
  ASSERT_TRUE(ReadBvhFile(SharedDataset(kCmu), BvhReadOptions{}, &source).ok());
  Rig robot;
  ASSERT_TRUE(LoadRig(SharedDataset(kRobot), RigLoadOptions{}, &robot).ok());
  Mapping mapping;
  ASSERT_TRUE(MapSkeletons(BvhSkeleton(source), robot.skeleton, MapOptions{}, &mapping).ok());
  SolveOptions solve;
  solve.target_from_source_axes = GuessTargetFromSourceAxes(robot);
  Cfg cfg;
  SolveReport report;
  const Status solved = SolveCfg(source, robot, mapping, solve, &cfg, &report);
  ASSERT_TRUE(solved.ok()) << solved.message();

  ApplyOptions apply;
  apply.target_from_source_axes = solve.target_from_source_axes;
  const Skeleton source_skeleton = BvhSkeleton(source);
  const double source_leg = EstimateLegLength(source_skeleton, GuessUpAxis(source_skeleton));
  const double target_leg = EstimateLegLength(robot.skeleton, GuessUpAxis(robot.skeleton));
  ASSERT_GT(source_leg, 0);
  apply.scale = target_leg / source_leg;

  PictureOptions options;
  options.source_name = "01_01.bvh";
  ASSERT_TRUE(ParseFrameSelection("::172", &options.frames).ok());  // 16 frames over the clip
  Scene scene;
  const Status built = BuildRetargetScene(source, robot, cfg, apply, options, &scene);
  ASSERT_TRUE(built.ok()) << built.message();
  ASSERT_EQ(scene.frame_numbers.size(), 16u);
  EXPECT_EQ(scene.up, UpAxis::kY);
  for (double e : scene.error_deg) EXPECT_TRUE(std::isfinite(e));

  options.render.width_px = 1800;
  options.render.height_px = 520;
  std::string png;
  DrawnGeometry geometry;
  ASSERT_TRUE(RenderPngToBytes(scene, options.render, &png, &geometry).ok());
  const Skeleton& t = robot.skeleton;
  const int head = t.Find("Head");
  // The robot's legs end at LowerLeg.*; Foot.* are IK helpers parented to the root bone.
  const std::vector<int> feet = {t.Find("LowerLeg.L"), t.Find("LowerLeg.R"), t.Find("Foot.L"), t.Find("Foot.R")};
  ASSERT_GE(head, 0);
  for (int foot : feet) ASSERT_GE(foot, 0);
  const DrawnTrack& target_row = geometry.tracks[1];
  for (size_t f = 0; f < scene.frame_numbers.size(); ++f) {
    for (int foot : feet) {
      // Pixel y grows downwards: the head must be drawn higher (smaller y) than each foot,
      // by a good part of the body (the robot's head is ~70% of its height above the feet).
      EXPECT_LT(target_row.joint_px[f][head].y() + 20, target_row.joint_px[f][foot].y())
          << "frame " << scene.frame_numbers[f] << " foot " << t.names[foot];
    }
  }
  Image image;
  ASSERT_TRUE(DecodePng(png, &image));
  EXPECT_GT(CountColour(image, geometry.tracks[1], kLeftColour), 100);
  EXPECT_GT(CountColour(image, geometry.tracks[1], kRightColour), 100);
}

TEST(RenderClip, PictureFromFilesTakesTheCfgsRecordedAxesAndScale) {
  RawBvh source;
  ASSERT_TRUE(ReadBvhFile(SharedDataset(kCmu), BvhReadOptions{}, &source).ok());
  Rig self;
  ASSERT_TRUE(LoadRig(SharedDataset(kCmu), RigLoadOptions{}, &self).ok());
  Cfg cfg = IdentityCfg(source.num_joints());
  // No bvhfit comment: the fallback C and the leg-length ratio, 1 for a rig onto itself.
  ApplyOptions apply = PictureApplyOptions(cfg, source, self, TorqueZUpFromYUp());
  EXPECT_TRUE(apply.target_from_source_axes.isApprox(TorqueZUpFromYUp()));
  EXPECT_NEAR(apply.scale, 1.0, 1e-12);
  // A recorded C and scale win.
  CfgProvenance provenance;
  provenance.source = "01_01.bvh";
  provenance.target = "01_01.bvh";
  provenance.scale = 0.25;
  cfg.comment = MakeCfgComment(provenance);
  apply = PictureApplyOptions(cfg, source, self, TorqueZUpFromYUp());
  EXPECT_TRUE(apply.target_from_source_axes.isApprox(Mat3::Identity()));
  EXPECT_NEAR(apply.scale, 0.25, 1e-12);

  bvhfit::testing::TempDir dir;
  bvhfit::testing::WriteFile(dir.File("id.cfg"), WriteCfg(cfg));
  const Status written = WriteRetargetPictureFromFiles(dir.File("p.png"), SharedDataset(kCmu), SharedDataset(kCmu),
                                                       RigLoadOptions{}, dir.File("id.cfg"), false);
  ASSERT_TRUE(written.ok()) << written.message();
  Image image;
  ASSERT_TRUE(DecodePng(bvhfit::testing::ReadFile(dir.File("p.png")), &image));
  EXPECT_EQ(image.width, 1400);  // defaults for two rows: 1400x560
  EXPECT_EQ(image.height, 560);
  // Refused: a picture that names an input, or is neither PNG nor GIF. Nothing written.
  EXPECT_FALSE(WriteRetargetPictureFromFiles(dir.File("id.cfg"), SharedDataset(kCmu), SharedDataset(kCmu),
                                             RigLoadOptions{}, dir.File("id.cfg"), false)
                   .ok());
  EXPECT_FALSE(CheckPicturePath(dir.File("p.bmp"), {}).ok());
  EXPECT_TRUE(CheckPicturePath(dir.File("p.GIF"), {}).ok());
}

}  // namespace
}  // namespace bvhfit::render
