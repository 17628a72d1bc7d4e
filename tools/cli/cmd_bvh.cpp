#include <CLI/CLI.hpp>

#include "tools/cli/commands.h"

namespace bvhfit::cli {

void RegisterBvhCommands(CLI::App& app) {}

}  // namespace bvhfit::cli
