// The fast writer paths that `batch` takes clip after clip must write the bytes of the
// plain ones: the .glb from the rig's JSON serialised once (tools/app/output.h
// OutputOptions::reuse_rig_json) against tinygltf writing a copy of the whole model.
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "cfg/apply.h"
#include "tests/real_data.h"
#include "tests/test_util.h"
#include "tools/app/app_solve.h"
#include "tools/app/output.h"

namespace bvhfit {
namespace {
using ::bvhfit::testing::ReadFile;
using ::bvhfit::testing::SharedDataset;
using ::bvhfit::testing::TempDir;

// The five rigs of the speed issue: IK feet under the root (RobotExpressive, Wizard),
// another exporter (girl), an embedded .gltf with a data-uri image (CesiumMan) and a rig
// with matrix nodes (RiggedFigure).
const char* const kRigs[] = {"gltf/quaternius_cc0/RobotExpressive_robot.glb", "gltf/quaternius_cc0/Wizard.glb",
                             "gltf/raylib_cc0/girl.glb", "gltf/khronos_cesium/CesiumMan_embedded.gltf",
                             "gltf/khronos_cesium/RiggedFigure.glb"};

// `clip` solved onto `rig` and applied with the solve's C and scale alone.
void SolveAndApply(const char* clip, const char* rig, const std::string& source_pose, app::SolvedPair* solved,
                   ApplyOptions* apply, TargetMotion* motion) {
  app::SolveArgs args;
  args.source = SharedDataset(clip);
  args.target = SharedDataset(rig);
  args.source_pose = source_pose;
  ASSERT_TRUE(app::LoadAndSolve(args, solved).ok());
  apply->target_from_source_axes = solved->options.target_from_source_axes;
  apply->scale = solved->options.scale;
  ASSERT_TRUE(ApplyCfg(solved->source, solved->rig, solved->cfg, *apply, motion).ok());
}

TEST(BatchGlbWriter, RigJsonSerialisedOnceWritesTheBytesOfTheWholeModel) {
  TempDir dir;
  int compared = 0;
  for (const char* rig : kRigs) {
    const std::int64_t made_before = app::GlbRigJsonsMade();
    // Two clips per rig in a row: the second meets the cached rig JSON (the first made it),
    // with another length and maybe other animated nodes.
    for (const char* clip : {testing::data::kCmu, testing::data::kBandaiWalk, testing::data::kDaz}) {
      SCOPED_TRACE(std::string(rig) + " " + clip);
      app::SolvedPair solved;
      ApplyOptions apply;
      TargetMotion motion;
      ASSERT_NO_FATAL_FAILURE(SolveAndApply(clip, rig, "auto", &solved, &apply, &motion));
      app::OutputOptions fast, plain;
      plain.reuse_rig_json = false;
      const std::string fast_path = dir.File("fast.glb"), plain_path = dir.File("plain.glb");
      ASSERT_TRUE(app::WriteTargetMotion(fast_path, solved.rig, motion, "clip", fast).ok());
      ASSERT_TRUE(app::WriteTargetMotion(plain_path, solved.rig, motion, "clip", plain).ok());
      const std::string fast_bytes = ReadFile(fast_path), plain_bytes = ReadFile(plain_path);
      ASSERT_GT(plain_bytes.size(), 1000u);
      EXPECT_TRUE(fast_bytes == plain_bytes) << "sizes " << fast_bytes.size() << " and " << plain_bytes.size();
      // Through WriteAppliedMotion (apply's and retarget's path) as well.
      ASSERT_TRUE(app::WriteAppliedMotion(fast_path, solved.source, solved.rig, solved.cfg, apply, "clip", fast).ok());
      EXPECT_TRUE(ReadFile(fast_path) == plain_bytes);
      ++compared;
    }
    // CesiumMan's image is a data uri (tinygltf would write it again): that rig takes the
    // plain path; every .glb rig serialises its JSON once for its three clips.
    const bool embedded_image = std::string(rig).find("CesiumMan") != std::string::npos;
    EXPECT_EQ(app::GlbRigJsonsMade() - made_before, embedded_image ? 0 : 1) << rig;
  }
  EXPECT_EQ(compared, 15);
}

TEST(BatchGlbWriter, TheRigJsonPreparedAheadIsTheOneTheWriterTakes) {
  // retarget prepares a .glb rig's JSON on its second core (PrepareGlbOutput) while the
  // motion is made: the writer must then find it (make none of its own) and write the plain
  // path's bytes. A rig whose skeleton has matrix nodes (RiggedFigure) is left to the writer,
  // and so is one whose image tinygltf would write again (CesiumMan).
  TempDir dir;
  int prepared_rigs = 0;
  for (const char* rig : kRigs) {
    SCOPED_TRACE(rig);
    app::SolvedPair solved;
    ApplyOptions apply;
    TargetMotion motion;
    ASSERT_NO_FATAL_FAILURE(SolveAndApply(testing::data::kCmu, rig, "rest", &solved, &apply, &motion));
    const std::int64_t before_prepare = app::GlbRigJsonsMade();
    app::PrepareGlbOutput(solved.rig);
    const std::int64_t after_prepare = app::GlbRigJsonsMade();
    const std::string name(rig);
    const bool left_to_writer = name.find("CesiumMan") != std::string::npos || name.find("RiggedFigure") != std::string::npos;
    if (left_to_writer) EXPECT_EQ(after_prepare, before_prepare) << "prepared a JSON the writer cannot take";
    prepared_rigs += !left_to_writer;
    app::OutputOptions plain;
    plain.reuse_rig_json = false;
    ASSERT_TRUE(app::WriteTargetMotion(dir.File("fast.glb"), solved.rig, motion, "clip").ok());
    if (!left_to_writer) EXPECT_EQ(app::GlbRigJsonsMade(), after_prepare) << "the writer made its own rig JSON";
    ASSERT_TRUE(app::WriteTargetMotion(dir.File("plain.glb"), solved.rig, motion, "clip", plain).ok());
    EXPECT_TRUE(ReadFile(dir.File("fast.glb")) == ReadFile(dir.File("plain.glb")));
  }
  EXPECT_EQ(prepared_rigs, 3);
}

}  // namespace
}  // namespace bvhfit
