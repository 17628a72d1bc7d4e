#include <CLI/CLI.hpp>

#include "tools/cli/commands.h"

namespace bvhfit::cli {

void RegisterSolveCommands(CLI::App& app) {}

}  // namespace bvhfit::cli
