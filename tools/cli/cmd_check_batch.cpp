#include <CLI/CLI.hpp>

#include "tools/cli/commands.h"

namespace bvhfit::cli {

void RegisterCheckBatchCommands(CLI::App& app) {}

}  // namespace bvhfit::cli
