// The application layer shared by the subcommands: option parsing helpers that several
// subcommands use (up axis, scale), and loading a motion source by extension.
#pragma once

#include <string>

#include "src/bvh.h"
#include "src/rig.h"
#include "src/status.h"

namespace bvhfit::app {

// Exit codes shared by every subcommand.
constexpr int kExitOk = 0;
constexpr int kExitCheckFailed = 1;
constexpr int kExitBadInput = 2;

// Prints "bvhfit: <message>" to stderr and returns kExitBadInput.
int ReportError(const Status& status);

}  // namespace bvhfit::app
