// A real client reads bvhfit's output: tests/js/three_check.mjs loads the retargeted .glb
// with three.js (GLTFLoader, AnimationMixer) and the source BVH (BVHLoader) and measures
// world-space segment directions itself, with none of bvhfit's C++ code. Needs node and
// npm `three` (tools/setup.sh installs it into build/node_modules-three); without them
// every case is skipped with a message.
//
// Thresholds are what the code reaches today plus a margin (see each case); they are
// meant to be tightened as the fit improves. BrokenCfgFails shows they can fail.
#include <sys/wait.h>

#include <cstdio>
#include <regex>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "tests/test_util.h"

namespace bvhfit {
namespace {

using testing::RunCli;
using testing::SharedDataset;
using testing::TempDir;

std::string Shell(const std::string& command, int* exit_code) {
  std::string out;
  std::FILE* p = ::popen(command.c_str(), "r");
  if (!p) return out;
  char buf[4096];
  size_t n;
  while ((n = std::fread(buf, 1, sizeof buf, p)) > 0) out.append(buf, n);
  const int status = ::pclose(p);
  *exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return out;
}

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

  CheckResult Check(const std::string& source, const std::string& glb, const std::string& map,
                    const std::vector<std::string>& extra = {}) {
    std::string command = "node " + Quote(testing::SourcePath("tests/js/three_check.mjs")) + " --three " +
                          Quote(modules_) + " --source " + Quote(source) + " --glb " + Quote(glb) + " --map " +
                          Quote(map);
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
    if (r.json.contains("floor")) {
      std::printf("  lowest skinned vertex %.3f leg lengths from the rest floor\n",
                  r.json["floor"]["min_leg"].get<double>());
    }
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

TEST_F(ThreeClient, CmuOntoRobotExpressive) {
  const CheckResult r = Retarget(SharedDataset(kCmu), SharedDataset(kRobot));
  ExpectPairs(r, BVHFIT_THREE_ROBOT_MEAN, BVHFIT_THREE_ROBOT_P95, BVHFIT_THREE_ROBOT_AVERAGE);
}

}  // namespace
}  // namespace bvhfit
