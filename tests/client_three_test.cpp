// A real client reads bvhfit's output: tests/js/three_check.mjs loads the retargeted .glb
// with three.js (GLTFLoader, AnimationMixer) and the source BVH (BVHLoader) and measures
// world-space segment directions itself, with none of bvhfit's C++ code. Needs node and
// npm `three` (tools/setup.sh installs it into build/node_modules-three); without them
// every case is skipped with a message.
//
// Thresholds are what the code reaches today plus a margin (see each case); they are
// meant to be tightened as the fit improves. BrokenCfgFails shows they can fail.
#include <sys/wait.h>

#include <algorithm>
#include <cstdio>
#include <regex>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#ifdef BVHFIT_HAVE_ASSIMP
#include <assimp/cimport.h>
#include <assimp/scene.h>
#endif

#include "src/bvh.h"
#include "src/skeleton.h"
#include "tests/real_data.h"
#include "tests/test_util.h"

namespace bvhfit {
namespace {

using testing::RunCli;
using testing::SharedDataset;
using testing::TempDir;

std::string Shell(const std::string& command, int* exit_code) { return testing::RunShell(command, exit_code); }

std::string Quote(const std::string& s) { return "'" + std::regex_replace(s, std::regex("'"), "'\\''") + "'"; }

// The folder that holds node_modules/three, or "".
std::string ThreeModules() {
  for (const std::string& dir : {std::string(BVHFIT_BINARY_DIR) + "/node_modules-three",
                                 std::string(BVHFIT_SOURCE_DIR) + "/build/node_modules-three"}) {
    if (testing::FileExists(dir + "/node_modules/three/package.json")) return dir;
  }
  return "";
}

struct CheckResult {
  nlohmann::json json;
  std::string log;  // what the script printed, for failure messages
};

// Issue 13's goal per clip x rig pair (pooled over its segments): mean < 2, p95 < 8 degrees.
struct PooledLimits {
  double pair_mean, pair_p95;
};
constexpr PooledLimits kPooledGoal{2.0, 8.0};

class ThreeClient : public ::testing::Test {
 protected:
  void SetUp() override {
    int code = -1;
    const std::string node = Shell("command -v node 2>/dev/null", &code);
    if (code != 0 || node.empty()) GTEST_SKIP() << "node is not installed: the three.js client check cannot run";
    modules_ = ThreeModules();
    if (modules_.empty()) {
      GTEST_SKIP() << "npm three is not installed (tools/setup.sh puts it in build/node_modules-three): the three.js "
                      "client check cannot run";
    }
  }

  // `bvhfit map --json` for the pair, as the script reads it.
  std::string MapFile(const std::string& source, const std::string& target) {
    const testing::CliResult map = RunCli({"map", source, target, "--json"});
    EXPECT_EQ(map.exit_code, 0) << map.err;
    const std::string path = dir_.File("map" + std::to_string(count_++) + ".json");
    testing::WriteFile(path, map.out);
    return path;
  }

  // `output` is a .glb, or a .bvh (a BVH target's output: three_check --bvh).
  CheckResult Check(const std::string& source, const std::string& output, const std::string& map,
                    const std::vector<std::string>& extra = {}) {
    const bool bvh = output.size() > 4 && output.compare(output.size() - 4, 4, ".bvh") == 0;
    std::string command = "node " + Quote(testing::SourcePath("tests/js/three_check.mjs")) + " --three " +
                          Quote(modules_) + " --source " + Quote(source) + (bvh ? " --bvh " : " --glb ") +
                          Quote(output) + " --map " + Quote(map);
    for (const std::string& e : extra) command += " " + Quote(e);
    int code = -1;
    CheckResult r;
    r.log = Shell(command + " 2>&1", &code);
    EXPECT_EQ(code, 0) << r.log;
    r.json = nlohmann::json::parse(r.log, nullptr, false);
    EXPECT_TRUE(r.json.is_object() && r.json.contains("pairs")) << r.log;
    return r;
  }

  // retarget SOURCE onto TARGET as .glb with `extra` options, then the three.js check.
  CheckResult Retarget(const std::string& source, const std::string& target,
                       const std::vector<std::string>& retarget_extra = {},
                       const std::vector<std::string>& check_extra = {}) {
    const std::string glb = dir_.File("out" + std::to_string(count_++) + ".glb");
    std::vector<std::string> args = {"retarget", source, target, "-o", glb};
    args.insert(args.end(), retarget_extra.begin(), retarget_extra.end());
    const testing::CliResult r = RunCli(args);
    EXPECT_EQ(r.exit_code, 0) << r.err;
    return Check(source, glb, MapFile(source, target), check_extra);
  }

  // Every measured pair's mean and p95 under the limits; prints the table either way.
  static void ExpectPairs(const CheckResult& r, double mean_limit_deg, double p95_limit_deg, double average_limit_deg) {
    ASSERT_TRUE(r.json.is_object()) << r.log;
    ASSERT_FALSE(r.json["pairs"].empty()) << "no segment was measured: " << r.log;
    for (const nlohmann::json& p : r.json["pairs"]) {
      const std::string name = p["source"].get<std::string>() + " / " + p["target"].get<std::string>();
      std::printf("  %-52s mean %7.3f  p95 %7.3f  max %7.3f\n", name.c_str(), p["mean"].get<double>(),
                  p["p95"].get<double>(), p["max"].get<double>());
      EXPECT_LT(p["mean"].get<double>(), mean_limit_deg) << name;
      EXPECT_LT(p["p95"].get<double>(), p95_limit_deg) << name;
    }
    std::printf("  average of pair means %.3f deg\n", r.json["mean"].get<double>());
    EXPECT_LT(r.json["mean"].get<double>(), average_limit_deg);
    ExpectPooled(r, kPooledGoal.pair_mean, kPooledGoal.pair_p95);
    if (r.json.contains("floor")) {
      std::printf("  lowest skinned vertex %.3f leg lengths from the rest floor\n",
                  r.json["floor"]["min_leg"].get<double>());
    }
  }

  // Issue 13's goal as it reads it, per clip x rig pair: mean and p95 over every sample of
  // every measured segment of the run together (three_check's "pair").
  static void ExpectPooled(const CheckResult& r, double mean_limit_deg, double p95_limit_deg) {
    ASSERT_TRUE(r.json.is_object() && r.json.contains("pair")) << "no pooled figure: " << r.log;
    const nlohmann::json& pair = r.json["pair"];
    std::printf("  pooled over %d samples: mean %.3f  p95 %.3f  max %.3f deg\n", pair["samples"].get<int>(),
                pair["mean"].get<double>(), pair["p95"].get<double>(), pair["max"].get<double>());
    EXPECT_LT(pair["mean"].get<double>(), mean_limit_deg);
    EXPECT_LT(pair["p95"].get<double>(), p95_limit_deg);
  }

  TempDir dir_;
  std::string modules_;
  int count_ = 0;
};

const char* kCmu = "bvh/assimp_cmu/01_01.bvh";
const char* kZUpWalk = "bvh/makehuman_rigs/walk1_mhx_dummy.bvh";
const char* kRobot = "gltf/quaternius_cc0/RobotExpressive_robot.glb";
const char* kGirl = "gltf/raylib_cc0/girl.glb";
const char* kCesium = "gltf/khronos_cesium/CesiumMan_embedded.gltf";
const char* kBandaiWalk = "bvh/bandai_namco/dataset-1_walk_normal_002.bvh";

// Limits: issue 13's goal, as three.js measures it: every pair's segment means under 2
// degrees and p95 under 8, the average of a pair's segment means under 1. Measured with
// three.js 0.187.0 at 40 times on the 12 pairs below: every segment mean at most 0.03
// degrees (segments whose two target nodes sit at one point at rest are listed as skipped).
struct Limits {
  double pair_mean, pair_p95, average;
};
constexpr Limits kGoal{2.0, 8.0, 1.0};
// The Z-up walk onto the robot: the same goal for the segments, upright within 15 degrees
// (measured: mean 3.0, max 4.75; before --source-up the robot lay at 98-102).
constexpr Limits kZUpLimits = kGoal;
// Issue 13's floor goal: the lowest LEG vertex (three_check's floor.legs_min_leg) never more
// than 0.07 leg lengths below the rest floor. Where the source's own feet go lower than
// that below the floor it usually stands on (floor.source_min_leg: Daz 02_02 reaches
// -0.14 of its leg), the target may go as low as the source does, in its own legs, less
// the 0.02 a foot may go below the floor before it is turned (kFootGroundAllowanceLeg),
// and no lower. Measured with --floor source (feet turned toward flat about the ankle when
// they would go under, cfg/foot_ground.h): see the table printed per pair.
constexpr double kFloorGoalLeg = -0.07;

// The floor limit of a pair: the goal, or the source's own figure when that is lower.
double FloorLimit(const nlohmann::json& floor) {
  const double source = floor.contains("source_min_leg") ? floor["source_min_leg"].get<double>() : 0.0;
  return std::min(kFloorGoalLeg, source - 0.02);
}

// Issue 13's 12 pairs: {CMU 01_01, Daz 02_02, Bandai walk} x {RobotExpressive, Wizard,
// girl, CesiumMan}.
TEST_F(ThreeClient, TwelvePairsMeetTheGoal) {
  const char* clips[] = {kCmu, "bvh/makehuman_cmu/02_02_cmu_daz.bvh", kBandaiWalk};
  const char* rigs[] = {kRobot, "gltf/quaternius_cc0/Wizard.glb", kGirl, kCesium};
  for (const char* clip : clips) {
    for (const char* rig : rigs) {
      SCOPED_TRACE(std::string(clip) + " -> " + rig);
      const CheckResult r = Retarget(SharedDataset(clip), SharedDataset(rig));
      ASSERT_TRUE(r.json.is_object() && r.json.contains("pairs")) << r.log;
      EXPECT_GE(r.json["pairs"].size(), 8u) << "too few segments measured: " << r.log;
      ExpectPairs(r, kGoal.pair_mean, kGoal.pair_p95, kGoal.average);
      ASSERT_TRUE(r.json.contains("floor") && r.json["floor"].contains("legs_min_leg")) << r.log;
      const nlohmann::json& floor = r.json["floor"];
      const double legs = floor["legs_min_leg"].get<double>(), limit = FloorLimit(floor);
      std::printf("  lowest leg vertex %.3f leg lengths (%s), source's own %.3f: limit %.3f%s\n", legs,
                  floor.value("legs_worst_node", std::string("?")).c_str(), floor.value("source_min_leg", 0.0), limit,
                  limit < kFloorGoalLeg ? " (the source's own, lower than the goal)" : "");
      EXPECT_GE(legs, limit);
    }
  }
}

// Issue 13's last two floor pairs: Biovision 10_01 (ankles ending in a sole marker, no toes)
// onto CesiumMan and RiggedFigure (feet with a toe joint). Before: lowest leg vertex -0.11
// and -0.13 leg lengths (toes aimed at the floor); the same goal as the pairs above.
TEST_F(ThreeClient, ToelessBiovisionFeetStayOnTheFloor) {
  for (const char* rig : {kCesium, "gltf/khronos_cesium/RiggedFigure.glb"}) {
    SCOPED_TRACE(rig);
    const CheckResult r = Retarget(SharedDataset("bvh/makehuman_cmu/10_01_cmu_biovision_style.bvh"), SharedDataset(rig));
    ASSERT_TRUE(r.json.is_object() && r.json.contains("pairs")) << r.log;
    ExpectPairs(r, kGoal.pair_mean, kGoal.pair_p95, kGoal.average);
    ASSERT_TRUE(r.json.contains("floor") && r.json["floor"].contains("legs_min_leg")) << r.log;
    const nlohmann::json& floor = r.json["floor"];
    const double legs = floor["legs_min_leg"].get<double>();
    std::printf("  lowest leg vertex %.3f leg lengths (%s), source's own %.3f: limit %.3f\n", legs,
                floor.value("legs_worst_node", std::string("?")).c_str(), floor.value("source_min_leg", 0.0),
                kFloorGoalLeg);
    EXPECT_GE(legs, kFloorGoalLeg);
  }
}

// Legs whose shape differs from the rig's rest legs (issue 13): assimp's boxing clip kneels
// (knee and toes on its floor) and stands on bent knees; a human clip stands the Fox up on
// legs of quite other proportions. The root height corrected from the rest poses alone put
// the legs under the floor (three.js: boxing -> girl -0.30, Daz 02_02 / boxing -> Fox -0.34 /
// -0.48 leg lengths); the body is lifted in such frames (cfg/foot_ground.h). The floor goal,
// and the segment goal for the girl.
TEST_F(ThreeClient, BentAndKneelingLegsStandOnTheFloor) {
  const std::string boxing = SharedDataset("bvh/assimp_boxing/Boxing_Toes.bvh");
  const std::string fox = SharedDataset(testing::data::kFox);
  const struct {
    std::string source, rig;
    bool humanoid;  // the Fox is not: `map` exits 1 (its pairs are guesses, still retarget's)
  } pairs[] = {{boxing, SharedDataset(kGirl), true}, {boxing, fox, false},
               {SharedDataset("bvh/makehuman_cmu/02_02_cmu_daz.bvh"), fox, false}};
  for (const auto& pair : pairs) {
    SCOPED_TRACE(pair.source + " -> " + pair.rig);
    const std::string glb = dir_.File("bent" + std::to_string(count_++) + ".glb");
    const testing::CliResult out = RunCli({"retarget", pair.source, pair.rig, "-o", glb});
    ASSERT_EQ(out.exit_code, 0) << out.err;
    const testing::CliResult map = RunCli({"map", pair.source, pair.rig, "--json"});
    EXPECT_EQ(map.exit_code, pair.humanoid ? 0 : 1) << map.err;
    const std::string map_file = dir_.File("bent" + std::to_string(count_++) + ".map.json");
    testing::WriteFile(map_file, map.out);
    const CheckResult r = Check(pair.source, glb, map_file);
    ASSERT_TRUE(r.json.is_object() && r.json.contains("floor") && r.json["floor"].contains("legs_min_leg")) << r.log;
    if (pair.humanoid) ExpectPairs(r, kGoal.pair_mean, kGoal.pair_p95, kGoal.average);
    const nlohmann::json& floor = r.json["floor"];
    std::printf("  lowest leg vertex %.3f leg lengths (%s, mean %.3f), source's own %.3f\n",
                floor["legs_min_leg"].get<double>(), floor.value("legs_worst_node", std::string("?")).c_str(),
                floor["mean_leg"].get<double>(), floor.value("source_min_leg", 0.0));
    EXPECT_GE(floor["legs_min_leg"].get<double>(), kFloorGoalLeg);
  }
}

// RobotExpressive x Biovision 10_01: both feet planted for 4 s while the pelvis winds up,
// on hips 5-6x wider (per leg length) than the scaled source's. Issue 13's goal per pair,
// pooled over its segments (measured: mean 0.65, p95 4.03), and the average of the segment
// means under 1. Its planted feet move as the source's (slide <= 1.2x, feet_test) only
// with follow's pelvis turn and a leg budget of 12 deg (cfg/foot_plant.cpp), so its
// thighs are off more than any other pair's segment: measured segment mean 3.18, p95
// 10.98 (before: legs within 2.25 deg, 1.81 / 2.25, at 2.56x the source's slide). The
// limits: those plus a margin, p95 at the leg budget (no thigh turns more).
constexpr Limits kRobotDoubleSupportLimits{3.5, 12.0, 1.0};
TEST_F(ThreeClient, RobotOnBiovisionDoubleSupportMeetsTheGoal) {
  const CheckResult r =
      Retarget(SharedDataset("bvh/makehuman_cmu/10_01_cmu_biovision_style.bvh"), SharedDataset(kRobot));
  ASSERT_TRUE(r.json.is_object() && r.json.contains("pairs")) << r.log;
  EXPECT_GE(r.json["pairs"].size(), 8u) << "too few segments measured: " << r.log;
  ExpectPairs(r, kRobotDoubleSupportLimits.pair_mean, kRobotDoubleSupportLimits.pair_p95,
              kRobotDoubleSupportLimits.average);
}

TEST_F(ThreeClient, ZUpWalkOntoRobotStandsUpright) {
  // The MHX walk is Z-up (`info`: +Z). Before --source-up the robot lay on its back:
  // hips -> neck 98-102 degrees from +Y in every frame. three.js turns the source itself
  // here (-90 about X) to compare directions.
  const CheckResult r = Retarget(SharedDataset(kZUpWalk), SharedDataset(kRobot), {},
                                 {"--upright", "Hips:Neck", "--source-rotate-x", "-90"});
  ASSERT_TRUE(r.json.contains("upright")) << r.log;
  std::printf("  hips -> neck from +Y: mean %.2f max %.2f deg\n", r.json["upright"]["mean"].get<double>(),
              r.json["upright"]["max"].get<double>());
  EXPECT_LT(r.json["upright"]["max"].get<double>(), 15.0);
  ExpectPairs(r, kZUpLimits.pair_mean, kZUpLimits.pair_p95, kZUpLimits.average);
}

// Clips whose root channels put the hips at their world's origin and the feet a leg below
// it (MHX's and MakeHuman's Z-up rigs, Biovision's debug.bvh, whose root channels are 0
// although its OFFSET stands the hips 38 above the feet): before, `--floor source` scaled
// that ground too and RobotExpressive stood 0.95-0.99 leg lengths under its own rest floor
// in three.js while bvhfit's summary, judged against the same moved ground, said -0.02.
// Measured after: lowest leg vertex -0.023 (MHX walk), -0.006 (debug.bvh), +0.017
// (MakeHuman T-pose). The same floor goal as every other pair.
TEST_F(ThreeClient, ClipsRootedAtTheirOriginStandOnTheFloor) {
  struct Case {
    const char* clip;
    std::vector<std::string> check;
  };
  const Case cases[] = {
      {kZUpWalk, {"--source-rotate-x", "-90"}},
      {"bvh/makehuman_rigs/tpose_default163.bvh", {"--source-rotate-x", "-90"}},
      {"bvh/biovision_classic/debug.bvh", {}},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.clip);
    const CheckResult r = Retarget(SharedDataset(c.clip), SharedDataset(kRobot), {}, c.check);
    ASSERT_TRUE(r.json.contains("floor") && r.json["floor"].contains("legs_min_leg")) << r.log;
    const double legs = r.json["floor"]["legs_min_leg"].get<double>();
    std::printf("  lowest leg vertex %.3f leg lengths from the rest floor\n", legs);
    EXPECT_GE(legs, kFloorGoalLeg);
    EXPECT_LE(legs, 0.07) << "standing feet float above the floor";
  }
}

// A quadruped (Fox: level spine, front legs named like arms, Y-up scene) retargets what
// maps and says what it could not measure. Before, `--target-up auto` took the level
// spine for "up" and called the rig Z-up: in three.js every segment was 88 degrees off on
// average (max 179.8) and the feet 1.5 leg lengths under the floor, while bvhfit's summary
// said 0.00. Measured after: every segment mean 0.00, lowest leg vertex +0.02.
TEST_F(ThreeClient, QuadrupedRetargetsWhatMapsInItsOwnUpAxis) {
  const std::string source = SharedDataset(kCmu), target = SharedDataset(testing::data::kFox);
  const std::string glb = dir_.File("fox.glb");
  const testing::CliResult r = RunCli({"retarget", source, target, "-o", glb});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("not a humanoid"), std::string::npos) << r.err;
  EXPECT_NE(r.out.find("target y-up"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("not measured: b_Head_05"), std::string::npos) << "the head has no tail: " << r.out;
  // `map` exits 1 on a target that is not humanoid (its pairs are guesses); the pairs are
  // still what retarget used.
  const testing::CliResult map = RunCli({"map", source, target, "--json"});
  EXPECT_EQ(map.exit_code, 1) << map.err;
  const std::string map_file = dir_.File("fox.map.json");
  testing::WriteFile(map_file, map.out);
  const CheckResult check = Check(source, glb, map_file);
  ASSERT_TRUE(check.json.is_object() && check.json.contains("pairs")) << check.log;
  EXPECT_GE(check.json["pairs"].size(), 8u) << check.log;
  ExpectPairs(check, kGoal.pair_mean, kGoal.pair_p95, kGoal.average);
  ASSERT_TRUE(check.json.contains("floor") && check.json["floor"].contains("legs_min_leg")) << check.log;
  EXPECT_GE(check.json["floor"]["legs_min_leg"].get<double>(), kFloorGoalLeg);
}

// BVH targets of every dialect, as three.js's BVHLoader plays the .bvh bvhfit writes: CMU
// 01_01 onto a Bandai, Biovision, MakeHuman (Y-up and Z-up), MHX (Z-up), boxing and Daz
// skeleton, and each output back onto CMU's. A Z-up target's output is viewed as three.js
// and Blender view a Z-up file (-90 about X, the turn --source-up z reads one with): facing
// kept, no extra turn; the way back reads it as a Z-up source (--source-up auto). Measured:
// every segment mean and max under 0.01 degrees both ways.
TEST_F(ThreeClient, BvhTargetsOfEveryDialectAndBack) {
  struct Case {
    const char* target;
    bool z_up;
  };
  const Case cases[] = {
      {"bvh/bandai_namco/dataset-1_walk_normal_002.bvh", false}, {"bvh/biovision_classic/example1.bvh", false},
      {"bvh/makehuman_rigs/mh-rigging351-benchmark1.bvh", false}, {"bvh/makehuman_rigs/tpose_default163.bvh", true},
      {kZUpWalk, true},
      {"bvh/assimp_boxing/Boxing_Toes.bvh", false},
      {"bvh/makehuman_cmu/02_02_cmu_daz.bvh", false},
  };
  const std::string cmu = SharedDataset(kCmu);
  for (const Case& c : cases) {
    SCOPED_TRACE(c.target);
    const std::string target = SharedDataset(c.target), there = dir_.File("there" + std::to_string(count_++) + ".bvh");
    testing::CliResult r = RunCli({"retarget", cmu, target, "-o", there});
    ASSERT_EQ(r.exit_code, 0) << r.err;
    std::vector<std::string> turn;
    if (c.z_up) turn = {"--target-rotate-x", "-90"};
    const CheckResult out = Check(cmu, there, MapFile(cmu, target), turn);
    EXPECT_GE(out.json["pairs"].size(), 10u) << out.log;
    ExpectPairs(out, kGoal.pair_mean, kGoal.pair_p95, kGoal.average);
    const std::string back = dir_.File("back" + std::to_string(count_++) + ".bvh");
    r = RunCli({"retarget", there, cmu, "-o", back});
    ASSERT_EQ(r.exit_code, 0) << r.err;
    std::vector<std::string> source_turn;
    if (c.z_up) source_turn = {"--source-rotate-x", "-90"};
    const CheckResult home = Check(there, back, MapFile(there, cmu), source_turn);
    EXPECT_GE(home.json["pairs"].size(), 10u) << home.log;
    ExpectPairs(home, kGoal.pair_mean, kGoal.pair_p95, kGoal.average);
  }
}

// The round trip through a Z-up BVH target keeps the facing: CMU 01_01 (walking +Z) onto
// MakeHuman's and MHX's Z-up skeletons, then that output back onto CMU's own skeleton, judged
// against the ORIGINAL clip in the same world (no turn on either side). Before, Torque's C
// (+Z forward -> +Y) wrote the Z-up output, which --source-up and three.js read back with
// -90 about X (+Y -> -Z): the clip came home turned 180 deg about vertical (three.js: every
// segment mean 73 deg on the way there, seen as a Z-up file). Measured: there, every segment
// mean under 0.04 deg; home against the original, limbs under 0.1 and the average 1.4 (MakeHuman)
// and 3.4 (MHX: no finger joints) deg, where a 180 deg turn gives tens of degrees.
TEST_F(ThreeClient, RoundTripThroughZUpBvhTargetKeepsFacing) {
  const std::string cmu = SharedDataset(kCmu);
  for (const char* z_up : {"bvh/makehuman_rigs/tpose_default163.bvh", kZUpWalk}) {
    SCOPED_TRACE(z_up);
    const std::string target = SharedDataset(z_up), there = dir_.File("there" + std::to_string(count_++) + ".bvh");
    testing::CliResult r = RunCli({"retarget", cmu, target, "-o", there});
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const CheckResult out = Check(cmu, there, MapFile(cmu, target), {"--target-rotate-x", "-90"});
    ExpectPairs(out, kGoal.pair_mean, kGoal.pair_p95, kGoal.average);
    const std::string back = dir_.File("back" + std::to_string(count_++) + ".bvh");
    r = RunCli({"retarget", there, cmu, "-o", back});
    ASSERT_EQ(r.exit_code, 0) << r.err;
    // Against the original: what the Z-up skeleton has no joint for (CMU's LowerBack and
    // Neck1 bends, its fingers) is lost on the way and judged only in the average; the legs,
    // feet and arms, which a 180 deg turn points the other way, meet the goal.
    const CheckResult home = Check(cmu, back, MapFile(cmu, cmu));
    ASSERT_TRUE(home.json.is_object() && home.json.contains("pairs")) << home.log;
    const std::regex limb("^(Left|Right)(UpLeg|Leg|Foot|Arm|ForeArm)->.*");
    int limbs = 0;
    for (const nlohmann::json& p : home.json["pairs"]) {
      const std::string name = p["source"].get<std::string>();
      std::printf("  home %-40s mean %7.3f  p95 %7.3f\n", name.c_str(), p["mean"].get<double>(), p["p95"].get<double>());
      if (!std::regex_match(name, limb)) continue;
      ++limbs;
      EXPECT_LT(p["mean"].get<double>(), kGoal.pair_mean) << name;
      EXPECT_LT(p["p95"].get<double>(), kGoal.pair_p95) << name;
    }
    EXPECT_GE(limbs, 10) << home.log;
    EXPECT_LT(home.json["mean"].get<double>(), 5.0) << home.log;
  }
}

// Sources whose mapped bones are joined through unmapped joints that turn: MHX's walk (a
// skipped spine joint) and MakeHuman's 163-joint benchmark pose (every spine, upper-leg and
// upper-arm twist joint bent in its one frame) onto rigs with fewer joints. A cfg line can
// only turn its bone as a whole, so the fit aims it at where the next mapped joint sits over
// the clip. Before: three.js saw the spine 6.4 deg off (MHX -> CesiumMan) and thighs 9.8 deg
// (benchmark -> girl, robot, Wizard) while bvhfit printed 0.00 or the same 9.8 as a fit
// residual. Measured: worst segment mean 0.74 (MHX spine), the benchmark pose 0.00.
TEST_F(ThreeClient, SourcesWithTurningUnmappedJointsMeetTheGoal) {
  // Both clips are Z-up in frame 0 (`info`: +Z; --source-up auto turns them): three.js turns
  // the source itself to compare.
  const struct {
    const char* source;
    const char* rig;
  } cases[] = {
      {kZUpWalk, kCesium},
      {"bvh/makehuman_rigs/benchmark_default163.bvh", kGirl},
      {"bvh/makehuman_rigs/benchmark_default163.bvh", kRobot},
      {"bvh/makehuman_rigs/benchmark_default163.bvh", kCesium},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(std::string(c.source) + " -> " + c.rig);
    const CheckResult r = Retarget(SharedDataset(c.source), SharedDataset(c.rig), {}, {"--source-rotate-x", "-90"});
    ASSERT_TRUE(r.json.is_object() && r.json.contains("pairs")) << r.log;
    EXPECT_GE(r.json["pairs"].size(), 8u) << r.log;
    ExpectPairs(r, kGoal.pair_mean, kGoal.pair_p95, kGoal.average);
  }
}

// A sparse rig (greenman: hands on the body, no arm chain, leaf shins, no feet, a root bone
// 0.88 behind the body) retargets what maps, exit 0, and says what it could not measure.
// Before, the root bone counted into its leg (auto scale 0.082 instead of 0.031): the root
// went 1.11 into the floor and bvhfit printed the lowest leg vertex -1.03 leg lengths.
TEST_F(ThreeClient, SparseRigRetargetsWhatMapsAndSaysWhatItCannotMeasure) {
  const std::string source = SharedDataset(kCmu), target = SharedDataset("gltf/raylib_cc0/greenman.glb");
  const std::string glb = dir_.File("greenman.glb");
  const testing::CliResult r = RunCli({"retarget", source, target, "-o", glb});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("not measured: planted-foot slide and floor penetration: no mapped pair has the role of a foot"),
            std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("not measured: leg_L"), std::string::npos) << r.out;
  const std::regex scale("scale = ([0-9.]+)");
  std::smatch m;
  ASSERT_TRUE(std::regex_search(r.out, m, scale)) << r.out;
  // The leg from where the legs start: hip_L -> leg_L, 0.543 against CMU's 17.32.
  EXPECT_NEAR(std::stod(m[1].str()), 0.0314, 0.002) << r.out;
  const CheckResult check = Check(source, glb, MapFile(source, target));
  EXPECT_GE(check.json["pairs"].size(), 2u) << check.log;
  ExpectPairs(check, kGoal.pair_mean, kGoal.pair_p95, kGoal.average);
}

TEST_F(ThreeClient, BandaiWalkFeetOnTheFloor) {
  // Bandai -> CesiumMan sank (lowest skinned vertex 0.23 leg lengths under the rest floor
  // on average, three.js measuring); --floor source (the default) lifts the root by the
  // difference of the two rest heights and keeps the feet (toes first) above the floor.
  const CheckResult r = Retarget(SharedDataset(kBandaiWalk), SharedDataset(kCesium));
  ASSERT_TRUE(r.json.contains("floor")) << r.log;
  const double mean = r.json["floor"]["mean_leg"].get<double>(), low = r.json["floor"]["min_leg"].get<double>();
  std::printf("  lowest skinned vertex vs the rest floor: mean %.3f, lowest %.3f leg lengths\n", mean, low);
  EXPECT_GE(low, kFloorGoalLeg);
  const CheckResult plain = Retarget(SharedDataset(kBandaiWalk), SharedDataset(kCesium), {"--floor", "none"});
  ASSERT_TRUE(plain.json.contains("floor")) << plain.log;
  EXPECT_LT(plain.json["floor"]["mean_leg"].get<double>(), mean - 0.02) << "--floor none keeps the plain scaled root";
}

TEST_F(ThreeClient, BrokenCfgFails) {
  // The limits can fail: the thigh's line turned 40 degrees further makes its segment
  // (and the ones below it) miss by about that much.
  const std::string source = SharedDataset(kCmu), target = SharedDataset(kGirl);
  const std::string cfg = dir_.File("girl.cfg"), broken = dir_.File("broken.cfg"), glb = dir_.File("broken.glb");
  ASSERT_EQ(RunCli({"solve", source, target, "-o", cfg}).exit_code, 0);
  const std::string map = MapFile(source, target);
  int thigh = -1;
  const nlohmann::json mapping = nlohmann::json::parse(testing::ReadFile(map));
  for (const nlohmann::json& p : mapping["pairs"]) {
    if (p["role"] == "LeftUpperLeg") thigh = p["source"];
  }
  ASSERT_GE(thigh, 0);
  std::string text = testing::ReadFile(cfg);
  const std::regex line("(^|\n)(" + std::to_string(thigh) + ";[0-9]+;)\\([^)]*\\)");
  ASSERT_TRUE(std::regex_search(text, line)) << text;
  text = std::regex_replace(text, line, "$1$2(40.0000,0.0000,0.0000)", std::regex_constants::format_first_only);
  testing::WriteFile(broken, text);
  const testing::CliResult r = RunCli({"apply", source, target, "--cfg", broken, "-o", glb});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const CheckResult check = Check(source, glb, map);
  double worst = 0;
  for (const nlohmann::json& p : check.json["pairs"]) worst = std::max(worst, p["mean"].get<double>());
  std::printf("  worst pair mean with the broken line: %.2f deg\n", worst);
  EXPECT_GT(worst, kGoal.pair_mean) << check.log;
  EXPECT_GT(worst, 20.0) << check.log;
}

#ifdef BVHFIT_HAVE_ASSIMP
// World position of node `name` at animation key `key`, composing Assimp's own node
// transforms and animation channels (what an Assimp-based client shows).
bool AssimpWorldPosition(const aiScene* scene, const std::string& name, unsigned key, Vec3* out) {
  const aiNode* node = scene->mRootNode->FindNode(name.c_str());
  if (!node || scene->mNumAnimations == 0) return false;
  const aiAnimation* anim = scene->mAnimations[0];
  aiMatrix4x4 world;
  for (const aiNode* n = node; n; n = n->mParent) {
    aiMatrix4x4 local = n->mTransformation;
    for (unsigned c = 0; c < anim->mNumChannels; ++c) {
      const aiNodeAnim* ch = anim->mChannels[c];
      if (std::string(ch->mNodeName.C_Str()) != n->mName.C_Str()) continue;
      const aiVector3D p = ch->mPositionKeys[std::min(key, ch->mNumPositionKeys - 1)].mValue;
      const aiQuaternion q = ch->mRotationKeys[std::min(key, ch->mNumRotationKeys - 1)].mValue;
      local = aiMatrix4x4(aiVector3D(1, 1, 1), q, p);
    }
    world = local * world;
  }
  *out = Vec3(world.a4, world.b4, world.c4);
  return true;
}

TEST(BvhOutputClients, AssimpPlaysEveryJointWhereBvhfitPutsIt) {
  // RobotExpressive's IK feet and pole targets sit under a container above the hips: in
  // the .bvh they are children of the root with position channels. Assimp's BVH importer
  // must place them (and every other joint) where bvhfit's own reader does.
  TempDir dir;
  const std::string out = dir.File("robot.bvh");
  const testing::CliResult r = RunCli({"retarget", SharedDataset(kCmu), SharedDataset(kRobot), "-o", out});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  RawBvh bvh;
  BvhReadOptions options;
  options.position_mode = PositionMode::kReplace;
  ASSERT_TRUE(ReadBvhFile(out, options, &bvh).ok());
  const Skeleton skeleton = BvhSkeleton(bvh);
  const aiScene* scene = aiImportFile(out.c_str(), 0);
  ASSERT_NE(scene, nullptr) << aiGetErrorString();
  int moving = 0;
  for (const BvhJoint& j : bvh.joints) moving += j.parent != kNoParent && j.channels.size() == 6 ? 1 : 0;
  EXPECT_GE(moving, 2) << "the IK feet have position channels";
  std::vector<Transform> local, world;
  for (std::int64_t f : {std::int64_t{0}, bvh.num_frames / 3, bvh.num_frames - 1}) {
    BvhFrameLocal(bvh, f, &local);
    LocalToWorld(skeleton, local, &world);
    for (int j = 0; j < bvh.num_joints(); ++j) {
      Vec3 p;
      ASSERT_TRUE(AssimpWorldPosition(scene, bvh.joints[j].name, static_cast<unsigned>(f), &p)) << bvh.joints[j].name;
      EXPECT_LT((p - world[j].translation).norm(), 1e-3) << "frame " << f << " " << bvh.joints[j].name;
    }
  }
  aiReleaseImport(scene);
}
#endif

}  // namespace
}  // namespace bvhfit
