// The public API (include/bvhfit/bvhfit.h) gives what the CLI gives: the same cfg, the
// same frames as cfg/apply.h, the same output files, and the CLI's error messages with
// their file, line and column.
#include "bvhfit/bvhfit.h"

#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "cfg/apply.h"
#include "src/asf.h"
#include "src/bvh_axes.h"
#include "src/quat_io.h"
#include "tests/test_util.h"
#include "tools/app/app_apply.h"

namespace bvhfit::testing {
namespace {

namespace api = bvhfit::api;

const char* kSource = "bvh/assimp_cmu/01_01.bvh";
const char* kTarget = "gltf/quaternius_cc0/RobotExpressive_robot.glb";

class ApiTest : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!FileExists(SharedDataset(kSource)) || !FileExists(SharedDataset(kTarget))) {
      GTEST_SKIP() << "needs ../shared/datasets";
    }
    source_path_ = SharedDataset(kSource);
    target_path_ = SharedDataset(kTarget);
    ASSERT_TRUE(api::LoadSource(source_path_, {}, &source_)) << "load source";
    ASSERT_TRUE(api::LoadRig(target_path_, {}, &rig_)) << "load rig";
    const api::Status mapped = api::Map(source_, rig_, {}, &mapping_);
    ASSERT_TRUE(mapped) << mapped.message;
    const api::Status solved = api::Solve(source_, rig_, mapping_, {}, &solution_);
    ASSERT_TRUE(solved) << solved.message;
  }
  std::string source_path_, target_path_;
  api::Source source_;
  api::Rig rig_;
  api::Mapping mapping_;
  api::Solution solution_;
  TempDir dir_;
};

TEST_F(ApiTest, SolveWritesTheCliCfg) {
  const CliResult cli = RunCli({"solve", source_path_, target_path_, "-o", dir_.File("cli.cfg")});
  ASSERT_EQ(cli.exit_code, 0) << cli.err;
  ASSERT_TRUE(api::WriteCfgFile(dir_.File("api.cfg"), solution_.cfg));
  const std::string cli_cfg = ReadFile(dir_.File("cli.cfg"));
  ASSERT_GT(solution_.cfg.lines.size(), 10u);
  EXPECT_EQ(ReadFile(dir_.File("api.cfg")), cli_cfg);
  EXPECT_EQ(api::CfgText(solution_.cfg), cli_cfg);
  EXPECT_NE(solution_.report_json.find("\"bones\""), std::string::npos);
  EXPECT_NE(cli.out.find(solution_.summary.substr(0, solution_.summary.find('\n'))), std::string::npos);
  // Reading it back gives the same lines.
  api::Cfg read;
  ASSERT_TRUE(api::ReadCfgFile(dir_.File("cli.cfg"), &read));
  EXPECT_EQ(api::CfgText(read), cli_cfg);
}

TEST_F(ApiTest, MapIsTheCliMapping) {
  const CliResult cli = RunCli({"map", source_path_, target_path_, "--json"});
  ASSERT_TRUE(cli.exit_code == 0 || cli.exit_code == 1) << cli.err;
  EXPECT_EQ(mapping_.json, cli.out);
  ASSERT_FALSE(mapping_.pairs.empty());
  EXPECT_EQ(mapping_.pairs[0].source_name, source_.joint_names()[mapping_.pairs[0].source]);
}

TEST_F(ApiTest, ApplyFramesEqualsApplyCfg) {
  // The cfg as a file holds it (4 decimals), on both sides.
  api::Cfg written;
  ASSERT_TRUE(api::ParseCfg(api::CfgText(solution_.cfg), "walk.cfg", &written));
  api::ApplyPlan plan;
  const api::Status prepared = api::PrepareApply(source_, rig_, written, {}, &plan);
  ASSERT_TRUE(prepared) << prepared.message;
  ASSERT_EQ(plan.num_nodes(), rig_.num_nodes());
  ASSERT_EQ(plan.num_frames(), source_.num_frames());
  // The same inputs through the library the CLI's apply uses.
  RawBvh bvh;
  ASSERT_TRUE(ReadMotionSource({source_path_}, "", &bvh).ok());
  ASSERT_TRUE(ApplySourceUp("auto", &bvh).ok());
  Rig rig;
  ASSERT_TRUE(LoadRig(target_path_, RigLoadOptions{}, &rig).ok());
  Cfg cfg;
  ASSERT_TRUE(ParseCfg(api::CfgText(solution_.cfg), "cfg", &cfg).ok());
  app::ApplyArgs args;
  args.source = source_path_;
  args.target = target_path_;
  ApplyOptions options;
  ASSERT_TRUE(app::ChooseApplyOptions(args, bvh, rig, cfg, &options).ok());
  TargetMotion motion;
  ASSERT_TRUE(ApplyCfg(bvh, rig, cfg, options, &motion).ok());
  EXPECT_EQ(plan.translation_node(), motion.translation_node);

  const int nodes = plan.num_nodes();
  const std::int64_t first = 100, count = 50;
  std::vector<double> rotations(count * nodes * 4), translations(count * nodes * 3);
  ASSERT_TRUE(api::ApplyFrames(plan, first, count, rotations.data(), translations.data()));
  for (std::int64_t k = 0; k < count; ++k) {
    for (int n = 0; n < nodes; ++n) {
      const Transform& t = motion.Frame(first + k)[n];
      const size_t i = static_cast<size_t>(k * nodes + n);
      const std::array<double, 4> q = QuatToXyzw(t.rotation);
      for (int a = 0; a < 4; ++a) ASSERT_EQ(rotations[4 * i + a], q[a]) << "frame " << first + k << " node " << n;
      for (int a = 0; a < 3; ++a) ASSERT_EQ(translations[3 * i + a], t.translation[a]);
    }
  }
  // Out of range: an error, nothing written.
  const api::Status bad = api::ApplyFrames(plan, plan.num_frames() - 1, 2, rotations.data(), nullptr);
  EXPECT_FALSE(bad);
  EXPECT_NE(bad.message.find("expected a range within"), std::string::npos) << bad.message;
}

TEST_F(ApiTest, WriteOutputIsTheCliApply) {
  ASSERT_TRUE(api::WriteCfgFile(dir_.File("walk.cfg"), solution_.cfg));
  const CliResult cli =
      RunCli({"apply", source_path_, target_path_, "--cfg", dir_.File("walk.cfg"), "-o", dir_.File("cli.bvh")});
  ASSERT_EQ(cli.exit_code, 0) << cli.err;
  api::Cfg read;  // what `apply --cfg` reads
  ASSERT_TRUE(api::ReadCfgFile(dir_.File("walk.cfg"), &read));
  const api::Status written = api::WriteOutput(source_, rig_, read, {}, dir_.File("api.bvh"));
  ASSERT_TRUE(written) << written.message;
  EXPECT_TRUE(ReadFile(dir_.File("api.bvh")) == ReadFile(dir_.File("cli.bvh")));
  // An output that would replace an input is refused, and the input is untouched.
  const std::string before = ReadFile(dir_.File("walk.cfg"));
  const api::Status refused = api::WriteOutput(source_, rig_, read, {}, source_path_);
  EXPECT_FALSE(refused);
  const api::Status bad_ext = api::WriteOutput(source_, rig_, read, {}, dir_.File("out.txt"));
  EXPECT_NE(bad_ext.message.find("unknown output format '.txt'"), std::string::npos) << bad_ext.message;
  EXPECT_EQ(ReadFile(dir_.File("walk.cfg")), before);
}

// --feet's values reach the API: "none" writes what `apply --feet none` writes, "follow"
// and the default what `apply` writes by default, and the two differ on this pair (its
// planted feet need the legs); an unknown value is refused naming the option.
TEST_F(ApiTest, FeetNoneAndFollowAreTheCliApply) {
  ASSERT_TRUE(api::WriteCfgFile(dir_.File("walk.cfg"), solution_.cfg));
  const CliResult none = RunCli({"apply", source_path_, target_path_, "--cfg", dir_.File("walk.cfg"), "-o",
                                 dir_.File("cli_none.bvh"), "--feet", "none"});
  ASSERT_EQ(none.exit_code, 0) << none.err;
  const CliResult follow =
      RunCli({"apply", source_path_, target_path_, "--cfg", dir_.File("walk.cfg"), "-o", dir_.File("cli_default.bvh")});
  ASSERT_EQ(follow.exit_code, 0) << follow.err;
  api::Cfg read;
  ASSERT_TRUE(api::ReadCfgFile(dir_.File("walk.cfg"), &read));
  api::ApplyOptions options;
  options.feet = "none";
  ASSERT_TRUE(api::WriteOutput(source_, rig_, read, options, dir_.File("api_none.bvh")));
  options.feet = "follow";
  ASSERT_TRUE(api::WriteOutput(source_, rig_, read, options, dir_.File("api_follow.bvh")));
  ASSERT_TRUE(api::WriteOutput(source_, rig_, read, {}, dir_.File("api_default.bvh")));
  EXPECT_TRUE(ReadFile(dir_.File("api_none.bvh")) == ReadFile(dir_.File("cli_none.bvh")));
  EXPECT_TRUE(ReadFile(dir_.File("api_follow.bvh")) == ReadFile(dir_.File("cli_default.bvh")));
  EXPECT_TRUE(ReadFile(dir_.File("api_default.bvh")) == ReadFile(dir_.File("cli_default.bvh")));
  EXPECT_FALSE(ReadFile(dir_.File("cli_none.bvh")) == ReadFile(dir_.File("cli_default.bvh")));
  options.feet = "hold";
  const api::Status bad = api::WriteOutput(source_, rig_, read, options, dir_.File("api_bad.bvh"));
  EXPECT_FALSE(bad);
  EXPECT_NE(bad.message.find("--feet hold: expected none, follow or plant"), std::string::npos) << bad.message;
  EXPECT_FALSE(FileExists(dir_.File("api_bad.bvh")));
  options.feet = "follow";
  options.classic = true;
  const api::Status classic = api::WriteOutput(source_, rig_, read, options, dir_.File("api_bad.bvh"));
  EXPECT_NE(classic.message.find("--feet follow with --classic"), std::string::npos) << classic.message;
}

// The options `apply` has after the rotation retarget reach the API: the same file as
// `apply --feet plant --root-motion in-place`, and frames through PrepareApply equal to
// the apply path's with those options.
// --stride reaches the API: "scaled" writes what `apply --stride scaled` writes, and that
// differs from the default (feet), so the option is not silently dropped on the way.
TEST_F(ApiTest, StrideIsTheCliApply) {
  ASSERT_TRUE(api::WriteCfgFile(dir_.File("walk.cfg"), solution_.cfg));
  const CliResult cli = RunCli({"apply", source_path_, target_path_, "--cfg", dir_.File("walk.cfg"), "-o",
                                dir_.File("cli_scaled.bvh"), "--stride", "scaled"});
  ASSERT_EQ(cli.exit_code, 0) << cli.err;
  const CliResult plain =
      RunCli({"apply", source_path_, target_path_, "--cfg", dir_.File("walk.cfg"), "-o", dir_.File("cli_feet.bvh")});
  ASSERT_EQ(plain.exit_code, 0) << plain.err;
  api::Cfg read;
  ASSERT_TRUE(api::ReadCfgFile(dir_.File("walk.cfg"), &read));
  api::ApplyOptions options;
  options.stride = "scaled";
  const api::Status written = api::WriteOutput(source_, rig_, read, options, dir_.File("api_scaled.bvh"));
  ASSERT_TRUE(written) << written.message;
  EXPECT_TRUE(ReadFile(dir_.File("api_scaled.bvh")) == ReadFile(dir_.File("cli_scaled.bvh")));
  EXPECT_FALSE(ReadFile(dir_.File("cli_feet.bvh")) == ReadFile(dir_.File("cli_scaled.bvh")));
  options.stride = "glide";
  const api::Status bad = api::WriteOutput(source_, rig_, read, options, dir_.File("api_bad.bvh"));
  EXPECT_FALSE(bad);
  EXPECT_NE(bad.message.find("glide"), std::string::npos) << bad.message;
}

TEST_F(ApiTest, FeetAndRootMotionAreTheCliApply) {
  ASSERT_TRUE(api::WriteCfgFile(dir_.File("walk.cfg"), solution_.cfg));
  const CliResult cli = RunCli({"apply", source_path_, target_path_, "--cfg", dir_.File("walk.cfg"), "-o",
                                dir_.File("cli.bvh"), "--feet", "plant", "--root-motion", "in-place"});
  ASSERT_EQ(cli.exit_code, 0) << cli.err;
  api::Cfg read;
  ASSERT_TRUE(api::ReadCfgFile(dir_.File("walk.cfg"), &read));
  api::ApplyOptions options;
  options.feet = "plant";
  options.root_motion = "in-place";
  const api::Status written = api::WriteOutput(source_, rig_, read, options, dir_.File("api.bvh"));
  ASSERT_TRUE(written) << written.message;
  EXPECT_TRUE(ReadFile(dir_.File("api.bvh")) == ReadFile(dir_.File("cli.bvh")));
  const CliResult plain =
      RunCli({"apply", source_path_, target_path_, "--cfg", dir_.File("walk.cfg"), "-o", dir_.File("plain.bvh")});
  ASSERT_EQ(plain.exit_code, 0) << plain.err;
  EXPECT_FALSE(ReadFile(dir_.File("plain.bvh")) == ReadFile(dir_.File("cli.bvh")));  // the options do something

  api::ApplyPlan plan, plain_plan;
  ASSERT_TRUE(api::PrepareApply(source_, rig_, read, options, &plan));
  ASSERT_TRUE(api::PrepareApply(source_, rig_, read, {}, &plain_plan));
  RawBvh bvh;
  ASSERT_TRUE(ReadMotionSource({source_path_}, "", &bvh).ok());
  ASSERT_TRUE(ApplySourceUp("auto", &bvh).ok());
  Rig rig;
  ASSERT_TRUE(LoadRig(target_path_, RigLoadOptions{}, &rig).ok());
  Cfg cfg;
  ASSERT_TRUE(ReadCfgFile(dir_.File("walk.cfg"), &cfg).ok());
  app::ApplyArgs args;
  args.source = source_path_;
  args.target = target_path_;
  args.feet = "plant";
  args.root_motion = "in-place";
  ApplyOptions apply;
  ASSERT_TRUE(app::ChooseApplyOptions(args, bvh, rig, cfg, &apply).ok());
  TargetMotion motion;
  ASSERT_TRUE(ApplyCfg(bvh, rig, cfg, apply, &motion).ok());
  const int nodes = plan.num_nodes();
  const std::int64_t first = 200, count = 300;
  std::vector<double> rotations(count * nodes * 4), translations(count * nodes * 3);
  std::vector<double> plain_translations(count * nodes * 3);
  ASSERT_TRUE(api::ApplyFrames(plan, first, count, rotations.data(), translations.data()));
  ASSERT_TRUE(api::ApplyFrames(plain_plan, first, count, nullptr, plain_translations.data()));
  EXPECT_NE(translations, plain_translations);
  for (std::int64_t k = 0; k < count; ++k) {
    for (int n = 0; n < nodes; ++n) {
      const Transform& t = motion.Frame(first + k)[n];
      const size_t i = static_cast<size_t>(k * nodes + n);
      const std::array<double, 4> q = QuatToXyzw(t.rotation);
      for (int a = 0; a < 4; ++a) ASSERT_EQ(rotations[4 * i + a], q[a]) << "frame " << first + k << " node " << n;
      for (int a = 0; a < 3; ++a) ASSERT_EQ(translations[3 * i + a], t.translation[a]);
    }
  }
  // Refused as the CLI refuses it.
  api::ApplyOptions bad;
  bad.root_motion = "sideways";
  api::ApplyPlan refused;
  const api::Status s = api::PrepareApply(source_, rig_, read, bad, &refused);
  EXPECT_EQ(s.message, "--root-motion sideways: expected keep, in-place or extract");
  EXPECT_FALSE(refused.ready());
}

// `--torque` reaches the API: the same .dsq as `apply --torque tge`, and a bad engine is
// the CLI's error with nothing written.
TEST_F(ApiTest, TorqueIsTheCliApply) {
  ASSERT_TRUE(api::WriteCfgFile(dir_.File("walk.cfg"), solution_.cfg));
  const CliResult cli = RunCli({"apply", source_path_, target_path_, "--cfg", dir_.File("walk.cfg"), "-o",
                                dir_.File("cli.dsq"), "--torque", "tge"});
  ASSERT_EQ(cli.exit_code, 0) << cli.err;
  api::Cfg read;
  ASSERT_TRUE(api::ReadCfgFile(dir_.File("walk.cfg"), &read));
  api::OutputOptions output;
  output.torque = "tge";
  const api::Status written = api::WriteOutput(source_, rig_, read, {}, dir_.File("api.dsq"), output);
  ASSERT_TRUE(written) << written.message;
  EXPECT_TRUE(ReadFile(dir_.File("api.dsq")) == ReadFile(dir_.File("cli.dsq")));
  output.torque = "unreal";
  const api::Status refused = api::WriteOutput(source_, rig_, read, {}, dir_.File("bad.dsq"), output);
  const CliResult bad = RunCli({"apply", source_path_, target_path_, "--cfg", dir_.File("walk.cfg"), "-o",
                                dir_.File("bad.dsq"), "--torque", "unreal"});
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_EQ("bvhfit: " + refused.message + "\n", bad.err);
  EXPECT_FALSE(FileExists(dir_.File("bad.dsq")));
}

TEST_F(ApiTest, CheckIsTheCliCheck) {
  ASSERT_TRUE(api::WriteCfgFile(dir_.File("walk.cfg"), solution_.cfg));
  const CliResult cli = RunCli({"check", source_path_, target_path_, "--cfg", dir_.File("walk.cfg"), "--json"});
  api::CheckResult result;
  const api::Status checked = api::CheckCfgFile(source_, rig_, dir_.File("walk.cfg"), {}, &result);
  ASSERT_TRUE(checked) << checked.message;
  EXPECT_EQ(result.exit_code, cli.exit_code);
  EXPECT_EQ(result.json, cli.out);
}

// A mapping edited by the caller is checked before the solver sees it.
TEST_F(ApiTest, EditedMappingOutOfRangeIsAnError) {
  api::Mapping edited = mapping_;
  edited.pairs[0].target = rig_.num_nodes();
  api::Solution out;
  const api::Status s = api::Solve(source_, rig_, edited, {}, &out);
  EXPECT_FALSE(s);
  EXPECT_NE(s.message.find("expected a source joint index in 0.."), std::string::npos) << s.message;
}

// Errors: exactly the CLI's message, with the file, line and column it names.
TEST(ApiErrors, BadBvhCarriesTheCliMessageAndLocation) {
  TempDir dir;
  const std::string bad = dir.File("bad.bvh");
  WriteFile(bad, "HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0 zero\n");
  api::Source source;
  const api::Status s = api::LoadSource(bad, {}, &source);
  ASSERT_FALSE(s);
  EXPECT_FALSE(source.loaded());
  EXPECT_EQ(s.file, bad);
  EXPECT_EQ(s.line, 4);
  EXPECT_GT(s.column, 0);
  const CliResult cli = RunCli({"solve", bad, bad, "-o", dir.File("out.cfg")});
  EXPECT_EQ(cli.exit_code, 2);
  EXPECT_EQ("bvhfit: " + s.message + "\n", cli.err);
}

// `check` reads its source as `solve` and the API do (one reader): a file that is not a
// .bvh or .amc is refused with the same message, not parsed as a BVH.
TEST(ApiErrors, CheckReadsTheSourceAsSolveAndTheApi) {
  if (!FileExists(SharedDataset(kSource)) || !FileExists(SharedDataset(kTarget))) GTEST_SKIP() << "needs ../shared/datasets";
  TempDir dir;
  const std::string walk = dir.File("walk.txt");
  WriteFile(walk, ReadFile(SharedDataset(kSource)));
  api::Source source;
  const api::Status s = api::LoadSource(walk, {}, &source);
  ASSERT_FALSE(s);
  EXPECT_NE(s.message.find("expected a .bvh (or CMU .amc) source motion"), std::string::npos) << s.message;
  WriteFile(dir.File("walk.cfg"), "# hand\n0;0;(0,0,0);(0,0,0);(0,0,0);(0,0,0);\n");
  const CliResult check = RunCli({"check", walk, SharedDataset(kTarget), "--cfg", dir.File("walk.cfg")});
  EXPECT_EQ(check.exit_code, 2);
  EXPECT_EQ(check.err, "bvhfit: " + s.message + "\n");
  const CliResult solve = RunCli({"solve", walk, SharedDataset(kTarget), "-o", dir.File("out.cfg")});
  EXPECT_EQ(solve.err, check.err);
}

TEST(ApiErrors, BadCfgLineAndMissingFiles) {
  TempDir dir;
  api::Cfg cfg;
  const api::Status s = api::ParseCfg("# comment\n0;0;(0,0,0);(0,0,0);(0,0,0);(0,0,0);\n1;2;(0,x,0)\n",
                                      dir.File("hand.cfg"), &cfg);
  ASSERT_FALSE(s);
  EXPECT_EQ(s.file, dir.File("hand.cfg"));
  EXPECT_EQ(s.line, 3);
  EXPECT_GT(s.column, 0);
  api::Rig rig;
  const api::Status missing = api::LoadRig(dir.File("none.glb"), {}, &rig);
  ASSERT_FALSE(missing);
  EXPECT_EQ(missing.file, dir.File("none.glb"));
  EXPECT_EQ(missing.line, 0);
  const api::Status bad_rest = api::LoadRig(dir.File("none.glb"), api::RigOptions{"pose", -1}, &rig);
  EXPECT_EQ(bad_rest.message, "--rest pose: expected bind or node");
  // Calls on nothing loaded say so.
  api::Mapping mapping;
  const api::Status unloaded = api::Map(api::Source(), rig, {}, &mapping);
  EXPECT_NE(unloaded.message.find("no source loaded"), std::string::npos);
}

}  // namespace
}  // namespace bvhfit::testing
