// Pictures draw the motion the output has: `render SOURCE RIG --cfg` and `retarget --picture`
// take the output's motion from the one place apply and retarget choose it (ChooseFloorAndFeet:
// the floor lift, `--stride`'s root path, `--feet`, `--root-motion`; app::PictureMotion), so
// the joints a picture draws are the joints the written .bvh holds, frame by frame.
#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "cfg/cfg.h"
#include "src/bvh.h"
#include "src/bvh_axes.h"
#include "src/rig.h"
#include "src/skeleton.h"
#include "src/skinned_mesh.h"
#include "src/rig_measure.h"
#include "tests/real_data.h"
#include "tests/test_util.h"
#include "tools/app/app_apply.h"
#include "tools/app/app_render.h"
#include "tools/app/output.h"
#include "tools/app/app_solve.h"
#include "tools/render/render.h"

namespace bvhfit {
namespace {

using testing::CliResult;
using testing::ReadFile;
using testing::RunCli;
using testing::SharedDataset;
using testing::TempDir;

struct Pair {
  const char* source;
  const char* rig;
};

// The rig's size: the extent of its rest joints along any axis.
double RigSize(const std::string& rig_path) {
  Rig rig;
  EXPECT_TRUE(LoadRig(rig_path, RigLoadOptions{}, &rig).ok());
  const std::vector<Vec3> rest = RestWorldPositions(rig.skeleton);
  Vec3 lo = rest[0], hi = rest[0];
  for (const Vec3& p : rest) lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
  return (hi - lo).maxCoeff();
}

// Per frame the scene's target track holds, the largest distance between a target joint
// it draws and the joint of the same name in the written .bvh (world positions, rig units).
double LargestDistanceToBvh(const render::Scene& scene, const RawBvh& written, int* compared_joints) {
  const render::Track& drawn = scene.tracks.back();
  const Skeleton written_skeleton = BvhSkeleton(written);
  std::map<std::string, int> drawn_joint;
  for (int j = 0; j < drawn.skeleton.size(); ++j) drawn_joint[drawn.skeleton.names[j]] = j;
  std::vector<std::pair<int, int>> same;  // written joint, drawn joint
  for (int j = 0; j < written_skeleton.size(); ++j) {
    const auto it = drawn_joint.find(written_skeleton.names[j]);
    if (it != drawn_joint.end()) same.emplace_back(j, it->second);
  }
  *compared_joints = static_cast<int>(same.size());
  double largest = 0.0;
  std::vector<Transform> world;
  for (size_t k = 0; k < scene.frame_numbers.size(); ++k) {
    BvhFrameWorld(written, scene.frame_numbers[k], &world);
    for (const auto& [w, d] : same) {
      largest = std::max(largest, (world[w].translation - drawn.world_from_joint[k][d].translation).norm());
    }
  }
  return largest;
}

// About 60 frames across the clip.
std::string EveryFrames(const std::string& source_path) {
  RawBvh source;
  EXPECT_TRUE(ReadBvhFile(source_path, BvhReadOptions{}, &source).ok());
  return "::" + std::to_string(std::max<std::int64_t>(1, source.num_frames / 60));
}

// `apply` with its default options (PrepareApplied chooses them, as apply does), written as
// .bvh with `decimals`.
Status ApplyAsBvh(const std::string& source_path, const std::string& rig_path, const std::string& cfg_path,
                  const std::string& out, int decimals) {
  app::ApplyArgs args;
  args.source = source_path;
  args.target = rig_path;
  args.cfg = cfg_path;
  args.output = out;
  RawBvh source;
  if (Status s = ReadBvhFile(source_path, BvhReadOptions{}, &source); !s) return s;
  if (Status s = ApplySourceUp(args.source_up, &source); !s) return s;
  Rig rig;
  if (Status s = LoadRig(rig_path, args.rig, &rig); !s) return s;
  Cfg cfg;
  if (Status s = ReadCfgFile(cfg_path, &cfg); !s) return s;
  app::AppliedOutput applied;
  if (Status s = app::PrepareApplied(args, source, rig, cfg, cfg_path, &applied); !s) return s;
  app::OutputOptions output;
  output.bvh_decimals = decimals;
  return app::WriteAppliedMotion(out, source, rig, cfg, applied.options, "walk", output);
}

class RenderMotionTest : public ::testing::TestWithParam<Pair> {};

// The default options (`--stride feet`, the floor lift): what render draws is what apply
// writes, within 1e-6 of the rig's size (written with 10 decimals), and what `retarget -o
// OUT.bvh` wrote within the rounding of its cfg file and 6 decimals.
TEST_P(RenderMotionTest, RenderDrawsTheJointsTheWrittenBvhHas) {
  TempDir dir;
  const std::string source = SharedDataset(GetParam().source), rig = SharedDataset(GetParam().rig);
  const std::string out = dir.File("walk.bvh"), precise = dir.File("precise.bvh");
  const CliResult r = RunCli({"retarget", source, rig, "-o", out});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  ASSERT_NE(r.out.find("stride: feet ("), std::string::npos) << "the pair should have a root path: " << r.out;
  const std::string cfg = app::CfgPathBeside(out);
  ASSERT_TRUE(ApplyAsBvh(source, rig, cfg, precise, 10).ok());
  app::RenderArgs args;
  args.source = source;
  args.second = rig;
  args.cfg = cfg;
  args.output = dir.File("walk.png");
  args.frames = EveryFrames(source);
  render::Scene scene;
  render::RenderOptions drawing;
  ASSERT_TRUE(app::BuildRenderScene(args, &scene, &drawing).ok());
  ASSERT_GE(scene.frame_numbers.size(), 30u);
  const double size = RigSize(rig);
  RawBvh written;
  ASSERT_TRUE(ReadBvhFile(precise, BvhReadOptions{}, &written).ok());
  int joints = 0;
  EXPECT_LE(LargestDistanceToBvh(scene, written, &joints), 1e-6 * size) << GetParam().rig;
  EXPECT_GT(joints, 15);
  // retarget applied its cfg as solved; render (and apply) read the cfg file's 4 decimals of
  // degrees, which --feet follow's leg IK carries to the feet (a near-straight knee's angle
  // moves a lot for a small change of reach): measured 7.1e-5 of the robot's size.
  ASSERT_TRUE(ReadBvhFile(out, BvhReadOptions{}, &written).ok());
  EXPECT_LE(LargestDistanceToBvh(scene, written, &joints), 2e-4 * size) << GetParam().rig;

  // The plain scaled root is another motion: the comparison sees the root path.
  args.stride = "scaled";
  render::Scene scaled;
  ASSERT_TRUE(app::BuildRenderScene(args, &scaled, &drawing).ok());
  EXPECT_GT(LargestDistanceToBvh(scaled, written, &joints), 1e-3 * size);
}

INSTANTIATE_TEST_SUITE_P(RealPairs, RenderMotionTest,
                         ::testing::Values(Pair{testing::data::kCmu, testing::data::kRobot},
                                           Pair{testing::data::kBandaiWalk, testing::data::kCesium}));

// `render --mesh` draws the ground line at the floor the output keeps the feet on. raylib's
// girl's bind pose floats a leg above her node pose, so her skinned rest floor is a leg above
// the ground she is placed on (three.js shows her feet on it: lowest leg vertex +0.05 leg
// lengths); a line at the rest floor drew her knee-deep under it.
TEST(RenderMotion, MeshStandsOnTheFloorTheOutputKeepsItsFeetOn) {
  TempDir dir;
  const std::string source = SharedDataset(testing::data::kCmu);
  const std::string rig = SharedDataset("gltf/raylib_cc0/girl.glb");
  const std::string out = dir.File("walk.bvh");
  const CliResult r = RunCli({"retarget", source, rig, "-o", out});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  app::RenderArgs args;
  args.source = source;
  args.second = rig;
  args.cfg = app::CfgPathBeside(out);
  args.output = dir.File("walk.png");
  args.frames = EveryFrames(source);
  args.mesh = true;
  render::Scene scene;
  render::RenderOptions drawing;
  ASSERT_TRUE(app::BuildRenderScene(args, &scene, &drawing).ok());
  const render::Track& girl = scene.tracks.back();
  ASSERT_TRUE(girl.mesh);
  ASSERT_TRUE(std::isfinite(girl.floor_height)) << "the ground line is not the output's floor";
  const Vec3 drawing_up = scene.up == render::UpAxis::kZ ? Vec3(Vec3::UnitZ()) : Vec3(Vec3::UnitY());
  const Vec3 up = (girl.drawing_from_track_axes.transpose() * drawing_up).normalized();
  double lowest = std::numeric_limits<double>::infinity(), rest_floor = lowest;
  std::vector<Vec3> skinned;
  for (const std::vector<Transform>& pose : girl.world_from_joint) {
    SkinVertices(*girl.mesh, pose, &skinned);
    for (const Vec3& v : skinned) lowest = std::min(lowest, up.dot(v));
  }
  for (const Vec3& v : girl.mesh->rest_positions) rest_floor = std::min(rest_floor, up.dot(v));
  const double leg = EstimateLegLength(girl.skeleton, up);
  // The case this is about: the rest floor is far above where the feet go.
  EXPECT_GT(rest_floor - lowest, 0.5 * leg);
  // Feet on the line: the lowest vertex over the walk within 0.05 leg lengths of it.
  EXPECT_NEAR(lowest, girl.floor_height, 0.05 * leg) << "rest floor " << rest_floor;
}

// `render` takes apply's post-rotation options with apply's values: a bad one is refused
// before anything is written, with the message apply gives.
TEST(RenderMotion, RefusesWhatApplyRefuses) {
  TempDir dir;
  const std::string source = SharedDataset(testing::data::kCmu), rig = SharedDataset(testing::data::kRobot);
  const std::string out = dir.File("walk.glb");
  ASSERT_EQ(RunCli({"retarget", source, rig, "-o", out}).exit_code, 0);
  const std::string cfg = app::CfgPathBeside(out);
  const CliResult glide = RunCli({"render", source, rig, "--cfg", cfg, "-o", dir.File("a.png"), "--stride", "glide"});
  EXPECT_EQ(glide.exit_code, 2);
  EXPECT_NE(glide.err.find("--stride"), std::string::npos) << glide.err;
  const CliResult classic =
      RunCli({"render", source, rig, "--cfg", cfg, "-o", dir.File("b.png"), "--classic", "--feet", "plant"});
  EXPECT_EQ(classic.exit_code, 2);
  EXPECT_NE(classic.err.find("--feet plant with --classic"), std::string::npos) << classic.err;
  EXPECT_FALSE(testing::FileExists(dir.File("a.png")));
  EXPECT_FALSE(testing::FileExists(dir.File("b.png")));
}

// `retarget --picture` draws what retarget wrote: with `--feet plant` the same picture as the
// one drawn from the written cfg with retarget's own options through PictureMotion, and not
// the rotations-only one (the plant bends the legs, which the front view shows).
TEST(RenderMotion, RetargetPictureDrawsTheWrittenMotion) {
  TempDir dir;
  const std::string source = SharedDataset(testing::data::kCmu), rig = SharedDataset(testing::data::kRobot);
  const std::string out = dir.File("walk.glb"), picture = dir.File("walk.png");
  const CliResult r = RunCli({"retarget", source, rig, "-o", out, "--picture", picture, "--feet", "plant"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::string cfg = app::CfgPathBeside(out);
  const std::string same = dir.File("same.png"), scaled = dir.File("scaled.png");
  ASSERT_TRUE(render::WriteRetargetPictureFromFiles(same, source, rig, RigLoadOptions{}, cfg, false, "auto",
                                                     app::PictureMotion("source", false, "plant", "keep", "", out),
                                                     app::PictureMeasurePairs())
                  .ok());
  ASSERT_TRUE(render::WriteRetargetPictureFromFiles(scaled, source, rig, RigLoadOptions{}, cfg, false, "auto",
                                                     app::PictureMotion("source", false, "none", "keep", "scaled", out),
                                                     app::PictureMeasurePairs())
                  .ok());
  EXPECT_TRUE(ReadFile(picture) == ReadFile(same)) << picture << " is not the picture of retarget's own options";
  EXPECT_FALSE(ReadFile(picture) == ReadFile(scaled)) << picture << " is the rotations-only picture";
}

// The number under each cell is the summary's measure: the mapping's roles judge the hips and
// chest by their body frame. Without them the robot's cells read 6.4 deg where the summary
// and `render` say 0.0.
TEST(RenderMotion, RetargetPictureMeasuresWithTheMappingsRoles) {
  TempDir dir;
  const std::string source = SharedDataset(testing::data::kCmu), rig = SharedDataset(testing::data::kRobot);
  const std::string out = dir.File("walk.glb"), picture = dir.File("walk.png");
  const CliResult r = RunCli({"retarget", source, rig, "-o", out, "--picture", picture});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::string cfg = app::CfgPathBeside(out);
  const app::ApplyArgs defaults;
  const render::OutputMotion motion =
      app::PictureMotion(defaults.floor, false, defaults.feet, defaults.root_motion, defaults.stride, out);
  const std::string with_roles = dir.File("roles.png"), without = dir.File("lines.png");
  ASSERT_TRUE(render::WriteRetargetPictureFromFiles(with_roles, source, rig, RigLoadOptions{}, cfg, false, "auto",
                                                     motion, app::PictureMeasurePairs())
                  .ok());
  ASSERT_TRUE(
      render::WriteRetargetPictureFromFiles(without, source, rig, RigLoadOptions{}, cfg, false, "auto", motion).ok());
  EXPECT_TRUE(ReadFile(picture) == ReadFile(with_roles)) << picture << " does not measure with the mapping's roles";
  EXPECT_FALSE(ReadFile(picture) == ReadFile(without)) << "the roles change nothing on the robot: the test shows nothing";
}

}  // namespace
}  // namespace bvhfit
