// The optional modules (src/module.h): a command that reads and writes only BVH/glTF/GLB
// never maps Assimp or Cairo, one that does not solve never maps Ceres, a command that draws
// loads the drawing module, and a module that is missing or does not fit is a clear error
// (exit 2, no output), never a crash.
#include <cstdlib>
#include <filesystem>
#include <iterator>
#include <string>
#include <utility>
#include <vector>

#include <gtest/gtest.h>

#include "src/module.h"
#include "src/rig_assimp.h"
#include "tests/test_util.h"
#include "tools/render/draw_module.h"

namespace bvhfit {
namespace {

namespace fs = std::filesystem;

// Sets an environment variable for the life of the object (RunCli's child inherits it).
class ScopedEnv {
 public:
  ScopedEnv(const char* name, const std::string& value) : name_(name) {
    if (const char* old = std::getenv(name)) old_ = old, had_ = true;
    ::setenv(name, value.c_str(), 1);
  }
  ~ScopedEnv() {
    if (had_) ::setenv(name_, old_.c_str(), 1);
    else ::unsetenv(name_);
  }
  ScopedEnv(const ScopedEnv&) = delete;
  ScopedEnv& operator=(const ScopedEnv&) = delete;

 private:
  const char* name_;
  std::string old_;
  bool had_ = false;
};

// A scratch folder, and BVHFIT_MODULE_DIR pointed at an empty folder inside it for the
// object's life: the one folder searched holds no module.
struct WithoutModules {
  testing::TempDir dir;
  std::string empty = MakeEmpty(dir.File("no_modules"));
  ScopedEnv env{"BVHFIT_MODULE_DIR", empty};
  static std::string MakeEmpty(const std::string& path) {
    fs::create_directory(path);
    return path;
  }
};

struct LoadedRun {
  testing::CliResult result;
  std::vector<std::string> objects;  // the shared objects the CLI had mapped at exit
};

// Runs the CLI with BVHFIT_DEBUG_LOADED_LIBRARIES, which lists what it mapped on stderr.
LoadedRun RunListingLibraries(const std::vector<std::string>& args) {
  ScopedEnv debug("BVHFIT_DEBUG_LOADED_LIBRARIES", "1");
  LoadedRun run;
  run.result = testing::RunCli(args);
  const std::string marker = "loaded: ";
  size_t at = 0;
  while ((at = run.result.err.find(marker, at)) != std::string::npos) {
    const size_t end = run.result.err.find('\n', at);
    run.objects.push_back(run.result.err.substr(at + marker.size(), end - at - marker.size()));
    at = end;
  }
  return run;
}

bool Maps(const LoadedRun& run, const std::string& library) {
  for (const std::string& path : run.objects) {
    if (fs::path(path).filename().string().rfind(library, 0) == 0) return true;
  }
  return false;
}

// The libraries only the modules may bring in: Assimp's and Cairo's (with what they link),
// and Ceres' (only a solve needs them).
const char* const kAssimpAndCairo[] = {"libassimp", "libcairo", "libgif", "libX11", "libfontconfig", "libdraco",
                                       "libbvhfit_assimp", "libbvhfit_draw"};
const char* const kCeres[] = {"libbvhfit_ceres", "libceres", "libglog", "libcholmod", "liblapack", "libgfortran"};

void ExpectNone(const LoadedRun& run, const char* const* libraries, size_t count) {
  // The list is real: the C++ runtime every run maps is in it.
  ASSERT_TRUE(Maps(run, "libstdc++")) << run.result.err;
  for (size_t i = 0; i < count; ++i) EXPECT_FALSE(Maps(run, libraries[i])) << libraries[i] << "\n" << run.result.err;
}
void ExpectNoOptionalLibrary(const LoadedRun& run) {
  ExpectNone(run, kAssimpAndCairo, std::size(kAssimpAndCairo));
}
void ExpectNoCeres(const LoadedRun& run) { ExpectNone(run, kCeres, std::size(kCeres)); }

TEST(Modules, VersionMapsNoAssimpCairoOrCeres) {
  const LoadedRun run = RunListingLibraries({"--version"});
  ASSERT_EQ(run.result.exit_code, 0) << run.result.err;
  ExpectNoOptionalLibrary(run);
  ExpectNoCeres(run);
}

TEST(Modules, BvhOntoGltfRetargetMapsNoAssimpOrCairoAndSolvesInTheCeresModule) {
  testing::TempDir dir;
  const std::string walk = testing::SourcePath("datasets/walk_cmu31.bvh");
  const std::string rig = testing::SourcePath("datasets/demo_rig.gltf");
  for (const char* ext : {".glb", ".bvh", ".gltf", ".dsq"}) {
    SCOPED_TRACE(ext);
    const std::string out = dir.File(std::string("walk") + ext);
    const LoadedRun run = RunListingLibraries({"retarget", walk, rig, "-o", out});
    ASSERT_EQ(run.result.exit_code, 0) << run.result.err;
    ASSERT_TRUE(testing::FileExists(out));
    ExpectNoOptionalLibrary(run);
    EXPECT_TRUE(Maps(run, "libbvhfit_ceres.so")) << "the solve runs in the Ceres module\n" << run.result.err;
  }
}

// Reading, applying a cfg and writing need no solve, so no Ceres.
TEST(Modules, InfoAndApplyMapNoCeres) {
  testing::TempDir dir;
  const std::string walk = testing::SourcePath("datasets/walk_cmu31.bvh");
  const std::string rig = testing::SourcePath("datasets/demo_rig.gltf");
  const std::string cfg = dir.File("walk.cfg");
  ASSERT_EQ(testing::RunCli({"solve", walk, rig, "-o", cfg}).exit_code, 0);
  LoadedRun run = RunListingLibraries({"info", rig});
  ASSERT_EQ(run.result.exit_code, 0) << run.result.err;
  ExpectNoCeres(run);
  ExpectNoOptionalLibrary(run);
  const std::string out = dir.File("walk.glb");
  run = RunListingLibraries({"apply", walk, rig, "--cfg", cfg, "-o", out});
  ASSERT_EQ(run.result.exit_code, 0) << run.result.err;
  ASSERT_TRUE(testing::FileExists(out));
  ExpectNoCeres(run);
  ExpectNoOptionalLibrary(run);
}

TEST(Modules, MissingCeresModuleFailsTheSolveClearly) {
  WithoutModules none;
  testing::TempDir& dir = none.dir;
  const std::string& empty = none.empty;
  const std::string out = dir.File("walk.glb");
  const testing::CliResult r = testing::RunCli({"retarget", testing::SourcePath("datasets/walk_cmu31.bvh"),
                                                testing::SourcePath("datasets/demo_rig.gltf"), "-o", out});
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_NE(r.err.find("fit: the solve needs the module libbvhfit_ceres.so"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find(empty + "/libbvhfit_ceres.so: cannot open shared object file"), std::string::npos) << r.err;
  EXPECT_FALSE(testing::FileExists(out));
  EXPECT_FALSE(testing::FileExists(dir.File("walk.cfg")));
}

TEST(Modules, RenderLoadsTheDrawingModuleAndNotAssimp) {
  testing::TempDir dir;
  const std::string walk = testing::SourcePath("datasets/walk_cmu31.bvh");
  const std::string png = dir.File("walk.png");
  const LoadedRun run = RunListingLibraries({"render", walk, "-o", png});
  ASSERT_EQ(run.result.exit_code, 0) << run.result.err;
  ASSERT_TRUE(testing::FileExists(png));
  EXPECT_TRUE(Maps(run, "libbvhfit_draw.so")) << run.result.err;
  EXPECT_TRUE(Maps(run, "libcairo")) << run.result.err;
  EXPECT_FALSE(Maps(run, "libassimp")) << run.result.err;
  EXPECT_FALSE(Maps(run, "libbvhfit_assimp")) << run.result.err;
}

// BVHFIT_MODULE_DIR names the only folder searched: an empty one has no module.
TEST(Modules, MissingDrawingModuleIsAClearErrorAndWritesNothing) {
  WithoutModules none;
  testing::TempDir& dir = none.dir;
  const std::string& empty = none.empty;
  const std::string png = dir.File("walk.png");
  const testing::CliResult r = testing::RunCli({"render", testing::SourcePath("datasets/walk_cmu31.bvh"), "-o", png});
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_NE(r.err.find(empty + "/libbvhfit_draw.so: cannot open shared object file"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("BVHFIT_MODULE_DIR"), std::string::npos) << r.err;
  EXPECT_FALSE(testing::FileExists(png));
  EXPECT_TRUE(fs::is_empty(empty));
}

TEST(Modules, MissingAssimpModuleIsAClearErrorNamingTheRig) {
  WithoutModules none;
  testing::TempDir& dir = none.dir;
  const std::string& empty = none.empty;
  const std::string dae = dir.File("rig.dae");
  testing::WriteFile(dae, "<COLLADA/>");  // never read: the module is looked for first
  const std::string out = dir.File("walk.bvh");
  const testing::CliResult r =
      testing::RunCli({"retarget", testing::SourcePath("datasets/walk_cmu31.bvh"), dae, "-o", out});
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_NE(r.err.find(dae + ": reading this rig through Assimp needs the module libbvhfit_assimp.so"),
            std::string::npos) << r.err;
  EXPECT_NE(r.err.find(empty + "/libbvhfit_assimp.so: cannot open shared object file"), std::string::npos) << r.err;
  EXPECT_FALSE(testing::FileExists(out));
}

// The module folder the build puts beside build/bin (where this test runs from).
std::string BuiltModule(const char* file) {
  for (const std::string& d : ModuleSearchDirs()) {
    if (testing::FileExists(d + "/" + file)) return d + "/" + file;
  }
  return std::string();
}

TEST(Modules, SearchStartsBesideTheExecutableAndItsLib) {
  const std::vector<std::string> dirs = ModuleSearchDirs();
  ASSERT_GE(dirs.size(), 2u);
  const std::string exe = fs::read_symlink("/proc/self/exe").string();
  EXPECT_EQ(dirs[0], fs::path(exe).parent_path().string());
  EXPECT_EQ(dirs[1], fs::path(exe).parent_path().string() + "/../lib");
  EXPECT_FALSE(BuiltModule(kAssimpModuleFile).empty()) << "the build puts the modules in build/lib";
  EXPECT_FALSE(BuiltModule(render::kDrawModuleFile).empty());
}

TEST(Modules, AFileWithoutTheFactoryIsRefusedNamingIt) {
  const std::string draw = BuiltModule(render::kDrawModuleFile);
  ASSERT_FALSE(draw.empty());
  testing::TempDir dir;
  // Another module under a name of its own (the registry keeps what it loads by name).
  fs::copy_file(draw, dir.File("libbvhfit_not_assimp.so"));
  ScopedEnv modules("BVHFIT_MODULE_DIR", dir.path());
  const void* table = nullptr;
  const Status s = LoadModuleTable("libbvhfit_not_assimp.so", kAssimpRigFactory, sizeof(AssimpRigModule),
                                   "reading x.fbx", &table);
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(table, nullptr);
  EXPECT_NE(s.message().find("reading x.fbx needs bvhfit_assimp_rig_module from the module " +
                             dir.File("libbvhfit_not_assimp.so")),
            std::string::npos) << s.message();
}

TEST(Modules, AModuleOfAnotherInterfaceIsRefused) {
  const void* table = nullptr;
  const Status s = LoadModuleTable(render::kDrawModuleFile, render::kDrawFactory, sizeof(render::DrawModule) + 8,
                                   "drawing a PNG", &table);
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(table, nullptr);
  EXPECT_NE(s.message().find("was built for another bvhfit"), std::string::npos) << s.message();
  // The right size loads it.
  ASSERT_TRUE(LoadModuleTable(render::kDrawModuleFile, render::kDrawFactory, sizeof(render::DrawModule),
                              "drawing a PNG", &table).ok());
  EXPECT_NE(table, nullptr);
}

}  // namespace
}  // namespace bvhfit
