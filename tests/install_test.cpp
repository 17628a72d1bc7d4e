// `cmake --install` into a temporary prefix, then a project outside the tree
// (tests/consumer/) built against it with CMake (find_package(bvhfit)) and with
// pkg-config (bvhfit.pc), run on shared data: its cfg and output must equal the CLI's.
#include <string>

#include <gtest/gtest.h>

#include "tests/test_util.h"

namespace bvhfit::testing {
namespace {

// A sanitizer tree installs sanitized static libraries: consumers must be built the same way.
#if defined(__SANITIZE_ADDRESS__)
constexpr bool kSanitized = true;
#else
constexpr bool kSanitized = false;
#endif
constexpr const char* kSanitizeFlags = "-fsanitize=address,undefined";

std::string Quote(const std::string& s) { return "'" + s + "'"; }

// Runs `command`, expecting exit 0; the output on failure.
::testing::AssertionResult RunOk(const std::string& command) {
  int code = -1;
  const std::string out = RunShell(command + " 2>&1", &code);
  if (code == 0) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << command << "\nexit " << code << "\n" << out;
}

class InstallTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new TempDir();
    prefix_ = dir_->File("prefix");
    installed_ = RunOk("cmake --install " + Quote(BVHFIT_BINARY_DIR) + " --prefix " + Quote(prefix_));
  }
  static void TearDownTestSuite() {
    delete dir_;
    dir_ = nullptr;
  }
  void SetUp() override { ASSERT_TRUE(installed_); }

  // The CLI's cfg and output for the pair, to compare the consumer's with.
  void ExpectSameAsCli(const std::string& consumer) {
    const std::string source = SharedDataset("bvh/assimp_cmu/01_01.bvh");
    const std::string target = SharedDataset("gltf/quaternius_cc0/RobotExpressive_robot.glb");
    const std::string work = dir_->File(::testing::UnitTest::GetInstance()->current_test_info()->name());
    ASSERT_TRUE(RunOk("mkdir -p " + Quote(work)));
    ASSERT_TRUE(RunOk(Quote(consumer) + " " + Quote(source) + " " + Quote(target) + " " + Quote(work + "/api.cfg") +
                    " " + Quote(work + "/api.bvh")));
    const CliResult solve = RunCli({"solve", source, target, "-o", work + "/cli.cfg"});
    ASSERT_EQ(solve.exit_code, 0) << solve.err;
    const CliResult apply = RunCli({"apply", source, target, "--cfg", work + "/cli.cfg", "-o", work + "/cli.bvh"});
    ASSERT_EQ(apply.exit_code, 0) << apply.err;
    const std::string cli_cfg = ReadFile(work + "/cli.cfg");
    ASSERT_GT(cli_cfg.size(), 100u);
    EXPECT_EQ(ReadFile(work + "/api.cfg"), cli_cfg);
    const std::string cli_bvh = ReadFile(work + "/cli.bvh");
    ASSERT_GT(cli_bvh.size(), 1000u);
    EXPECT_TRUE(ReadFile(work + "/api.bvh") == cli_bvh) << "the consumer's .bvh differs from `bvhfit apply`'s";
    // A bad source reaches the consumer as the CLI's message, exit 2, nothing written.
    const std::string bad = work + "/bad.bvh";
    WriteFile(bad, "HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0 zero\n");
    int code = -1;
    const std::string err = RunShell(Quote(consumer) + " " + Quote(bad) + " " + Quote(target) + " " +
                                         Quote(work + "/bad.cfg") + " " + Quote(work + "/bad_out.bvh") + " 2>&1",
                                     &code);
    const CliResult cli = RunCli({"solve", bad, target, "-o", work + "/bad_cli.cfg"});
    EXPECT_EQ(code, 2);
    EXPECT_EQ(cli.exit_code, 2);
    EXPECT_EQ(err, cli.err);
    EXPECT_FALSE(FileExists(work + "/bad.cfg"));
  }

  static TempDir* dir_;
  static std::string prefix_;
  static ::testing::AssertionResult installed_;
};

TempDir* InstallTest::dir_ = nullptr;
std::string InstallTest::prefix_;
::testing::AssertionResult InstallTest::installed_ = ::testing::AssertionFailure();

TEST_F(InstallTest, InstallsLibrariesHeadersCliAndPackages) {
  for (const char* f : {"include/bvhfit/bvhfit.h", "bin/bvhfit", "lib/libbvhfit_app.a", "lib/libbvhfit_core.a",
                        "lib/libbvhfit_solver.a", "lib/cmake/bvhfit/bvhfitConfig.cmake",
                        "lib/cmake/bvhfit/bvhfitTargets.cmake", "lib/pkgconfig/bvhfit.pc"}) {
    EXPECT_TRUE(FileExists(prefix_ + "/" + f)) << f;
  }
  // The installed CLI runs on its own.
  int code = -1;
  RunShell(Quote(prefix_ + "/bin/bvhfit") + " --help >/dev/null 2>&1", &code);
  EXPECT_EQ(code, 0);
  // The public header needs nothing but the standard library.
  EXPECT_TRUE(RunOk("echo '#include <bvhfit/bvhfit.h>' | c++ -std=c++17 -fsyntax-only -x c++ -I" +
                  Quote(prefix_ + "/include") + " -"));
}

// The modules (src/module.h) are installed beside the static libraries, and the installed
// CLI loads those, not the build tree's: it finds them from its own folder (P/bin/../lib).
TEST_F(InstallTest, InstalledCliLoadsTheInstalledModules) {
  for (const char* f : {"lib/libbvhfit_assimp.so", "lib/libbvhfit_draw.so", "lib/libbvhfit_ceres.so"}) {
    EXPECT_TRUE(FileExists(prefix_ + "/" + f)) << f;
  }
  const std::string png = dir_->File("installed.png");
  int code = -1;
  const std::string err = RunShell("BVHFIT_DEBUG_LOADED_LIBRARIES=1 " + Quote(prefix_ + "/bin/bvhfit") + " render " +
                                       Quote(SourcePath("datasets/walk_cmu31.bvh")) + " -o " + Quote(png) + " 2>&1",
                                   &code);
  ASSERT_EQ(code, 0) << err;
  EXPECT_TRUE(FileExists(png));
  EXPECT_NE(err.find("loaded: " + prefix_ + "/bin/../lib/libbvhfit_draw.so\n"), std::string::npos) << err;
}

TEST_F(InstallTest, CMakeConsumerMatchesCli) {
  if (!FileExists(SharedDataset("bvh/assimp_cmu/01_01.bvh"))) GTEST_SKIP() << "no ../shared/datasets";
  const std::string build = dir_->File("consumer-cmake");
  ASSERT_TRUE(RunOk("cmake -S " + Quote(SourcePath("tests/consumer")) + " -B " + Quote(build) +
                  " -DCMAKE_BUILD_TYPE=Release -DCMAKE_PREFIX_PATH=" + Quote(prefix_) +
                  (kSanitized ? " -DCMAKE_CXX_FLAGS=" + std::string(kSanitizeFlags) : std::string())));
  ASSERT_TRUE(RunOk("cmake --build " + Quote(build)));
  ExpectSameAsCli(build + "/bvhfit_consumer");
}

TEST_F(InstallTest, PkgConfigConsumerMatchesCli) {
  if (!FileExists(SharedDataset("bvh/assimp_cmu/01_01.bvh"))) GTEST_SKIP() << "no ../shared/datasets";
  const std::string exe = dir_->File("consumer-pkgconfig");
  ASSERT_TRUE(RunOk("c++ -std=c++17 -O2 " + std::string(kSanitized ? kSanitizeFlags : "") + " " + Quote(SourcePath("tests/consumer/consumer.cpp")) + " -o " + Quote(exe) +
                  " $(PKG_CONFIG_PATH=" + Quote(prefix_ + "/lib/pkgconfig") + " pkg-config --cflags --libs bvhfit)"));
  ExpectSameAsCli(exe);
}

}  // namespace
}  // namespace bvhfit::testing
