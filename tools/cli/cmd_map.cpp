#include <CLI/CLI.hpp>

#include "tools/cli/commands.h"

namespace bvhfit::cli {

void RegisterMapCommand(CLI::App& app) {}

}  // namespace bvhfit::cli
