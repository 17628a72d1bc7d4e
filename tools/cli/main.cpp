#include <CLI/CLI.hpp>

#include <cstdio>
#include <cstdlib>

#include "src/module.h"
#include "src/temp_registry.h"
#include "tools/cli/commands.h"

namespace bvhfit::cli {
int& ExitCode() {
  static int code = 0;
  return code;
}
}  // namespace bvhfit::cli

namespace {

// BVHFIT_DEBUG_LOADED_LIBRARIES set: at exit, every shared object the process mapped, one
// "loaded: PATH" line each on stderr (tests check that a command never loaded Assimp or
// Cairo: src/module.h).
void PrintLoadedObjects() {
  for (const std::string& path : bvhfit::LoadedObjectPaths()) std::fprintf(stderr, "loaded: %s\n", path.c_str());
}

}  // namespace

int main(int argc, char** argv) {
  // Ctrl-C, kill, a scheduler's SIGTERM: no `.NAME.tmpXXXXXXXX` left behind.
  bvhfit::InstallTempFileCleanupOnSignals();
  if (const char* debug = std::getenv("BVHFIT_DEBUG_LOADED_LIBRARIES"); debug != nullptr && *debug != '\0') {
    std::atexit(PrintLoadedObjects);
  }
  CLI::App app{"bvhfit: retarget BVH motion capture onto any character rig"};
  app.require_subcommand(1);
  app.set_version_flag("--version", "bvhfit 0.1.0");
  bvhfit::cli::RegisterBvhCommands(app);
  bvhfit::cli::RegisterApplyCommand(app);
  bvhfit::cli::RegisterMapCommand(app);
  bvhfit::cli::RegisterSolveCommands(app);
  bvhfit::cli::RegisterCheckBatchCommands(app);
  bvhfit::cli::RegisterRenderCommand(app);
  bvhfit::cli::RegisterConvertCommand(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);
    return code == 0 ? 0 : 2;  // usage errors are bad input
  }
  return bvhfit::cli::ExitCode();
}
