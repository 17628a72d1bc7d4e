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

// `--target-up y|z|auto` (tools/app/app_options.cpp): C = identity (y), Torque's
// TorqueZUpFromYUp() (z), or GuessTargetFromSourceAxes(rig) (auto, src/rig_measure.h).
// `note` (optional) says what was chosen and why.
Status TargetAxesFromOption(const std::string& target_up, const Rig& rig, Mat3* target_from_source_axes,
                            std::string* note = nullptr);
// `--scale S|auto`: S > 0, or auto = target leg length / source leg length
// (EstimateLegLength on each rest skeleton along its own guessed up axis); 1 with a note
// when a leg cannot be measured.
Status ScaleFromOption(const std::string& scale, const RawBvh& source, const Rig& rig, double* target_per_source,
                       std::string* note = nullptr);

}  // namespace bvhfit::app
