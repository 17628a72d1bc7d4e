// Replays every kept fuzz finding (tests/fuzz_regressions/<target>/) two ways:
//   1. in-process through the very harness the fuzzer ran (tools/fuzz/fuzz_<target>.cpp,
//      included here with its entry point renamed), in a forked child so a crash names
//      the file; under the ASan CI build this also catches the memory errors that
//      libFuzzer's sanitizers found;
//   2. through the CLI, which must exit 0 or 2 with no sanitizer report, never a signal.
#include <algorithm>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "tests/badinput_util.h"
#include "tests/test_util.h"

#define BVHFIT_FUZZ_ENTRY FuzzBvhOne
#include "tools/fuzz/fuzz_bvh.cpp"
#undef BVHFIT_FUZZ_ENTRY
#define BVHFIT_FUZZ_ENTRY FuzzCfgOne
#include "tools/fuzz/fuzz_cfg.cpp"
#undef BVHFIT_FUZZ_ENTRY
#define BVHFIT_FUZZ_ENTRY FuzzMapOne
#include "tools/fuzz/fuzz_map.cpp"
#undef BVHFIT_FUZZ_ENTRY
#define BVHFIT_FUZZ_ENTRY FuzzRigOne
#include "tools/fuzz/fuzz_rig.cpp"
#undef BVHFIT_FUZZ_ENTRY
#define BVHFIT_FUZZ_ENTRY FuzzGltfJsonOne
#include "tools/fuzz/fuzz_gltf_json.cpp"
#undef BVHFIT_FUZZ_ENTRY

namespace bvhfit::testing {
namespace {
namespace fs = std::filesystem;

using Harness = int (*)(const std::uint8_t*, std::size_t);

std::vector<std::string> Inputs(const std::string& target) {
  std::vector<std::string> files;
  const fs::path dir = SourcePath("tests/fuzz_regressions/" + target);
  if (!fs::exists(dir)) return files;
  for (const auto& entry : fs::directory_iterator(dir)) {
    if (entry.is_regular_file()) files.push_back(entry.path().string());
  }
  std::sort(files.begin(), files.end());
  return files;
}

void ReplayHarness(const std::string& target, Harness harness) {
  for (const std::string& file : Inputs(target)) {
    const std::string bytes = ReadFile(file);
    EXPECT_EXIT(
        {
          harness(reinterpret_cast<const std::uint8_t*>(bytes.data()), bytes.size());
          std::exit(0);
        },
        ::testing::ExitedWithCode(0), "")
        << file;
  }
}

TEST(FuzzRegressions, ThereAreInputsToReplay) {
  size_t n = 0;
  for (const char* target : {"bvh", "cfg", "map", "rig", "gltf_json"}) n += Inputs(target).size();
  EXPECT_GT(n, 0u) << "tests/fuzz_regressions is empty or missing";
}

TEST(FuzzRegressions, HarnessBvh) { ReplayHarness("bvh", FuzzBvhOne); }
TEST(FuzzRegressions, HarnessCfg) { ReplayHarness("cfg", FuzzCfgOne); }
TEST(FuzzRegressions, HarnessMap) { ReplayHarness("map", FuzzMapOne); }
TEST(FuzzRegressions, HarnessRig) { ReplayHarness("rig", FuzzRigOne); }
// The glTF pre-check target replays its own inputs and the rig inputs (same file kinds).
TEST(FuzzRegressions, HarnessGltfJson) {
  ReplayHarness("gltf_json", FuzzGltfJsonOne);
  ReplayHarness("rig", FuzzGltfJsonOne);
}

// Exit 0 or 2, and a 2 comes with the usual message naming the file.
void ExpectSurvived(const CliResult& r, const std::string& file, const std::string& what) {
  SCOPED_TRACE(what);
  EXPECT_TRUE(r.exit_code == 0 || r.exit_code == 2) << "exit " << r.exit_code << "; stderr: " << r.err.substr(0, 2000);
  EXPECT_EQ(r.err.find("Sanitizer"), std::string::npos) << r.err.substr(0, 2000);
  if (r.exit_code == 2) {
    // The same message rules as the generated corpus (tests/badinput_util.h).
    ExpectBadInput(r, file, 0, 0, false, what);
  }
}

TEST(FuzzRegressions, CliSurvivesEveryInput) {
  TempDir dir;
  const std::string example = SharedDataset("bvh/biovision_classic/example1.bvh");
  for (const std::string& file : Inputs("bvh")) {
    for (const std::vector<std::string>& args : std::vector<std::vector<std::string>>{
             {"info", file}, {"info", file, "--json"}, {"clean", file, "-o", dir.File("out.bvh")}}) {
      ExpectSurvived(RunCli(args), file, args[0] + " " + file);
    }
  }
  for (const std::string& file : Inputs("cfg")) {
    ExpectSurvived(RunCli({"apply", example, example, "--cfg", file, "-o", dir.File("out.bvh")}), file, "apply " + file);
  }
  for (const std::string& file : Inputs("map")) {
    ExpectSurvived(RunCli({"map", example, example, "--map", file}), file, "map " + file);
  }
  std::vector<std::string> rigs = Inputs("rig");
  for (const std::string& file : Inputs("gltf_json")) rigs.push_back(file);
  for (const std::string& file : rigs) {
    // The loader picks the format by extension: give the bytes the one the harness used.
    const std::string bytes = ReadFile(file);
    const std::string copy = dir.File(bytes.rfind("glTF", 0) == 0 ? "rig.glb" : "rig.gltf");
    WriteFile(copy, bytes);
    ExpectSurvived(RunCli({"info", copy}), copy, "info " + file);
    ExpectSurvived(RunCli({"info", copy, "--json"}), copy, "info --json " + file);
    fs::remove(copy);
  }
}

}  // namespace
}  // namespace bvhfit::testing
