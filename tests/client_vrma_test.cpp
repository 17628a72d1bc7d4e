// A real client plays bvhfit's VRM Animation: tests/js/vrma_check.mjs loads the .vrma with
// @pixiv/three-vrm-animation onto a VRM 1.0 avatar (`bvhfit-gen vrm`: T-pose, its own
// proportions, non-aligned local axes) loaded with @pixiv/three-vrm, plays it with three.js's
// AnimationMixer and compares world segment directions with the source BVH (BVHLoader),
// with none of bvhfit's C++ code. Needs node and the npm packages tools/setup.sh installs
// into build/node_modules-vrm; without them every case is skipped with a message.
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

std::string Quote(const std::string& s) { return "'" + std::regex_replace(s, std::regex("'"), "'\\''") + "'"; }

// The folder that holds node_modules/@pixiv/three-vrm-animation, or "".
std::string VrmModules() {
  for (const std::string& dir : {std::string(BVHFIT_BINARY_DIR) + "/node_modules-vrm",
                                 std::string(BVHFIT_SOURCE_DIR) + "/build/node_modules-vrm"}) {
    if (testing::FileExists(dir + "/node_modules/@pixiv/three-vrm-animation/package.json") &&
        testing::FileExists(dir + "/node_modules/@pixiv/three-vrm/package.json") &&
        testing::FileExists(dir + "/node_modules/three/package.json")) {
      return dir;
    }
  }
  return "";
}

class VrmaClient : public ::testing::Test {
 protected:
  void SetUp() override {
    int code = -1;
    const std::string node = testing::RunShell("command -v node 2>/dev/null", &code);
    if (code != 0 || node.empty()) GTEST_SKIP() << "node is not installed: the VRM Animation client check cannot run";
    modules_ = VrmModules();
    if (modules_.empty()) {
      GTEST_SKIP() << "npm @pixiv/three-vrm-animation, @pixiv/three-vrm or three is not installed (tools/setup.sh puts "
                      "them in build/node_modules-vrm): the VRM Animation client check cannot run";
    }
    avatar_ = Avatar("avatar.vrm", "");
  }

  // Runs bvhfit with `args` (which write `vrma`), then the client check of `vrma` on `avatar`.
  nlohmann::json RunAndCheck(const std::vector<std::string>& args, const std::string& source, const std::string& vrma,
                             const std::string& avatar, const std::string& check_extra = "") {
    const testing::CliResult r = RunCli(args);
    EXPECT_EQ(r.exit_code, 0) << r.err;
    const std::string command = "node " + Quote(testing::SourcePath("tests/js/vrma_check.mjs")) + " --modules " +
                                Quote(modules_) + " --source " + Quote(source) + " --vrma " + Quote(vrma) +
                                " --vrm " + Quote(avatar) + " " + check_extra;
    int code = -1;
    const std::string log = testing::RunShell(command + " 2>&1", &code);
    EXPECT_EQ(code, 0) << log;
    nlohmann::json json = nlohmann::json::parse(log, nullptr, false);
    EXPECT_TRUE(json.is_object() && json.contains("pairs")) << log;
    return json.is_object() ? json : nlohmann::json::object();
  }

  // convert SOURCE -o N.vrma (with `extra`), then the client check on the full avatar.
  nlohmann::json ConvertAndCheck(const std::string& source, const std::vector<std::string>& extra = {}) {
    const std::string vrma = dir_.File("out" + std::to_string(count_++) + ".vrma");
    std::vector<std::string> args = {"convert", source, "-o", vrma};
    args.insert(args.end(), extra.begin(), extra.end());
    return RunAndCheck(args, source, vrma, avatar_);
  }

  // An avatar from `bvhfit-gen vrm` with `extra` options.
  std::string Avatar(const std::string& name, const std::string& extra) {
    const std::string path = dir_.File(name);
    const std::string gen = std::string(BVHFIT_BINARY_DIR) + "/bin/bvhfit-gen";
    int code = -1;
    const std::string log = testing::RunShell(Quote(gen) + " vrm " + extra + " -o " + Quote(path) + " 2>&1", &code);
    EXPECT_EQ(code, 0) << log;
    return path;
  }

  // Prints the table; every segment's mean under `mean_limit_deg`.
  static void ExpectSegments(const nlohmann::json& r, double mean_limit_deg) {
    ASSERT_TRUE(r.contains("pairs")) << r.dump();
    ASSERT_GE(r["pairs"].size(), 10u) << "too few segments measured: " << r.dump();
    for (const nlohmann::json& p : r["pairs"]) {
      const std::string name = p["segment"].get<std::string>() + " (" + p["source"].get<std::string>() + ")";
      std::printf("  %-64s mean %7.3f  p95 %7.3f  max %7.3f\n", name.c_str(), p["mean"].get<double>(),
                  p["p95"].get<double>(), p["max"].get<double>());
      EXPECT_LT(p["mean"].get<double>(), mean_limit_deg) << name;
    }
    for (const nlohmann::json& s : r["skipped"]) {
      std::printf("  skipped %s: %s\n", s["segment"].get<std::string>().c_str(), s["why"].get<std::string>().c_str());
    }
    std::printf("  average of segment means %.4f deg; avatar hips %.3f m at rest, %.3f..%.3f m in the clip\n",
                r["mean"].get<double>(), r["hips"]["rest_height"].get<double>(), r["hips"]["min_height"].get<double>(),
                r["hips"]["max_height"].get<double>());
  }

  TempDir dir_;
  std::string modules_, avatar_;
  int count_ = 0;
};

// The bar: mean < 1 degree per segment, on a T-pose source and on sources whose
// rest is not a T-pose.
TEST_F(VrmaClient, SegmentsFollowTheSource) {
  for (const char* source :
       {"bvh/assimp_cmu/01_01.bvh", "bvh/makehuman_cmu/02_02_cmu_daz.bvh",
        "bvh/bandai_namco/dataset-1_walk_normal_002.bvh", "bvh/makehuman_cmu/10_01_cmu_biovision_style.bvh",
        "bvh/makehuman_cmu/12_03_cmu_mb.bvh", "bvh/makehuman_cmu/03_03_cmu_daz_fingers.bvh"}) {
    SCOPED_TRACE(source);
    std::printf("%s\n", source);
    const nlohmann::json r = ConvertAndCheck(SharedDataset(source));
    ExpectSegments(r, 1.0);
    if (!r.contains("hips")) continue;
    // The avatar stands on its floor: hips between a crouch and a jump of its own height.
    EXPECT_GT(r["hips"]["min_height"].get<double>(), 0.2 * r["hips"]["rest_height"].get<double>());
    EXPECT_LT(r["hips"]["max_height"].get<double>(), 2.0 * r["hips"]["rest_height"].get<double>());
  }
}

// `retarget SOURCE AVATAR.vrm -o OUT.vrma` keeps only the avatar's bones, so an avatar
// without chest, upper chest and shoulders plays the clip right; the full .vrma of `convert`
// does not play right on it (three-vrm-animation drops the tracks of bones the avatar lacks,
// and their children then turn from the wrong parent), which is why the target is used.
TEST_F(VrmaClient, RetargetOntoAMinimalAvatarKeepsItsBonesOnly) {
  const std::string source = SharedDataset("bvh/assimp_cmu/01_01.bvh");
  const std::string minimal = Avatar("minimal.vrm", "--minimal");
  const std::string fitted = dir_.File("fitted.vrma");
  const nlohmann::json r = RunAndCheck({"retarget", source, minimal, "-o", fitted}, source, fitted, minimal);
  ExpectSegments(r, 1.0);
  const std::string full = dir_.File("full.vrma");
  const nlohmann::json f = RunAndCheck({"convert", source, "-o", full}, source, full, minimal);
  ASSERT_TRUE(f.contains("mean") && f["mean"].is_number()) << f.dump();
  std::printf("  the full .vrma on the minimal avatar: average of segment means %.3f deg\n", f["mean"].get<double>());
  EXPECT_GT(f["mean"].get<double>(), 2.0);
}

// A Z-up source (MakeHuman's default rig, A-pose, 163 joints with fingers) is turned Y-up
// first; the client turns the BVH the same way to compare.
TEST_F(VrmaClient, ZUpSourceIsTurnedUpright) {
  const std::string source = SharedDataset("bvh/makehuman_rigs/benchmark_default163.bvh");
  const std::string vrma = dir_.File("zup.vrma");
  const nlohmann::json r = RunAndCheck({"convert", source, "-o", vrma}, source, vrma, avatar_, "--source-rotate-x -90");
  ExpectSegments(r, 1.0);
}

// The check can fail: a .vrma made with the wrong up axis (the figure lying down) is far off.
TEST_F(VrmaClient, WrongUpAxisFails) {
  const std::string source = SharedDataset("bvh/assimp_cmu/01_01.bvh");
  const nlohmann::json r = ConvertAndCheck(source, {"--source-up", "z"});
  ASSERT_TRUE(r.contains("mean") && r["mean"].is_number()) << r.dump();
  EXPECT_GT(r["mean"].get<double>(), 20.0);
}

}  // namespace
}  // namespace bvhfit
