// `bvhfit solve` and `bvhfit retarget` end to end on real files, and their bad-input
// contract: exit 2 and no output file.
#include <nlohmann/json.hpp>

#include "cfg/cfg.h"
#include "tests/test_util.h"

namespace bvhfit {
namespace {

using testing::FileExists;
using testing::RunCli;
using testing::SharedDataset;
using testing::SourcePath;
using testing::TempDir;

const std::string kCmu = SharedDataset("bvh/assimp_cmu/01_01.bvh");

TEST(SolveCli, WritesACfgAndAReport) {
  TempDir dir;
  const auto r = RunCli({"solve", kCmu, SourcePath("datasets/demo_rig.gltf"), "-o", dir.File("out.cfg"), "--report",
                         dir.File("r.json")});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  Cfg cfg;
  ASSERT_TRUE(ReadCfgFile(dir.File("out.cfg"), &cfg).ok());
  EXPECT_GE(cfg.lines.size(), 15u);  // the demo rig's body: hips, spine, neck, head, arms, legs
  const nlohmann::json report = nlohmann::json::parse(testing::ReadFile(dir.File("r.json")));
  ASSERT_EQ(report["bones"].size(), cfg.lines.size());
  for (const auto& bone : report["bones"]) {
    EXPECT_TRUE(bone.contains("residual_deg"));
    EXPECT_FALSE(bone["twist"].get<std::string>().empty());
    EXPECT_GT(bone["confidence"].get<double>(), 0.0);
  }
  EXPECT_NE(r.out.find("upperarm_l"), std::string::npos) << r.out;  // the per-bone summary
}

// The one measure (cfg/bone_measure.h) in the report and the summary: every bone says
// how it is judged, the leaves included; a bone without a tail says so with null, never 0.
TEST(SolveCli, ReportAndSummaryCarryTheBoneMeasure) {
  TempDir dir;
  // --feet none: the fit's own directions. The default (follow) turns this rig's legs where
  // its wide hips would make planted feet slide (thighs up to 15.6 deg; bvhfit-eval --feet).
  const auto r = RunCli({"retarget", kCmu, SharedDataset("gltf/quaternius_cc0/RobotExpressive_robot.glb"), "-o",
                         dir.File("robot.glb"), "--report", dir.File("r.json"), "--feet", "none"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json report = nlohmann::json::parse(testing::ReadFile(dir.File("r.json")));
  ASSERT_TRUE(report.contains("measure"));
  EXPECT_LT(report["measure"]["mean_deg"].get<double>(), 2.0);
  EXPECT_LE(report["measure"]["hips_change_max_deg"].get<double>(), 5.0);
  int body_frames = 0;
  for (const auto& bone : report["bones"]) {
    ASSERT_TRUE(bone.contains("measure")) << bone.dump();
    const std::string kind = bone["measure"]["kind"].get<std::string>();
    body_frames += kind == "body-frame";
    if (kind == "not-measured") {
      EXPECT_TRUE(bone["measure"]["mean_deg"].is_null()) << bone.dump();
    } else {
      EXPECT_LT(bone["measure"]["max_deg"].get<double>(), 8.0) << bone.dump();
    }
    // The shins end at the detached IK feet: measured, not "follows its parent".
    if (bone["role"] == "LeftLowerLeg") EXPECT_EQ(kind, "segment") << bone.dump();
  }
  EXPECT_EQ(body_frames, 2);  // hips and chest
  EXPECT_NE(r.out.find("bone directions: mean"), std::string::npos) << r.out;
  // Issue 20: the planted-foot slide is measured now, per foot.
  EXPECT_NE(r.out.find("feet: left: planted slide source "), std::string::npos) << r.out;
  EXPECT_EQ(r.out.find("planted-foot slide: not computed"), std::string::npos) << r.out;
}

TEST(RetargetCli, WritesTheMotionAndTheCfgBesideIt) {
  TempDir dir;
  const auto r = RunCli({"retarget", kCmu, SourcePath("datasets/demo_rig.gltf"), "-o", dir.File("walk.glb"),
                         "--source-pose", "auto"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(FileExists(dir.File("walk.glb")));
  EXPECT_TRUE(FileExists(dir.File("walk.cfg")));
  const auto bvh = RunCli({"retarget", kCmu, SourcePath("datasets/demo_rig.gltf"), "-o", dir.File("walk.bvh")});
  ASSERT_EQ(bvh.exit_code, 0) << bvh.err;
  EXPECT_TRUE(FileExists(dir.File("walk.bvh")));
}

TEST(SolveCli, BadInputExitsTwoAndWritesNothing) {
  TempDir dir;
  const std::string rig = SourcePath("datasets/demo_rig.gltf");
  testing::WriteFile(dir.File("truncated.bvh"), "HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0 0\n  CHANNELS 3 Xrot");
  testing::WriteFile(dir.File("bad.map"), "this line has no equals sign\n");
  const std::vector<std::vector<std::string>> cases = {
      {"solve", dir.File("missing.bvh"), rig, "-o", dir.File("o.cfg")},
      {"solve", dir.File("truncated.bvh"), rig, "-o", dir.File("o.cfg")},
      {"solve", kCmu, dir.File("missing.glb"), "-o", dir.File("o.cfg")},
      {"solve", kCmu, rig, "-o", dir.File("o.cfg"), "--source-pose", "frame:x"},
      {"solve", kCmu, rig, "-o", dir.File("o.cfg"), "--source-pose", "frame:999999"},
      {"solve", kCmu, rig, "-o", dir.File("o.cfg"), "--map", dir.File("bad.map")},
      {"solve", kCmu, rig, "-o", dir.File("o.txt")},
      {"retarget", kCmu, rig, "-o", dir.File("o.fbx")},
      {"retarget", dir.File("truncated.bvh"), rig, "-o", dir.File("o.glb")},
      {"retarget", kCmu, rig, "-o", dir.File("o.glb"), "--scale", "-3"},
  };
  for (const auto& args : cases) {
    const auto r = RunCli(args);
    std::string line;
    for (const auto& a : args) line += a + " ";
    EXPECT_EQ(r.exit_code, 2) << line << "\n" << r.err;
    EXPECT_FALSE(r.err.empty()) << line;
    for (const char* f : {"o.cfg", "o.txt", "o.fbx", "o.glb"}) EXPECT_FALSE(FileExists(dir.File(f))) << line;
  }
  // -o naming an input is refused before anything is read or written.
  const std::string copy = dir.File("copy.bvh");
  testing::WriteFile(copy, testing::ReadFile(kCmu));
  const auto same = RunCli({"retarget", copy, rig, "-o", copy});
  EXPECT_EQ(same.exit_code, 2);
  EXPECT_EQ(testing::ReadFile(copy), testing::ReadFile(kCmu));
}

}  // namespace
}  // namespace bvhfit
