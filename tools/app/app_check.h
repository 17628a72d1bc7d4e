// `bvhfit check` on loaded inputs, the one path of the command (tools/cli) and of
// bvhfit::api::Check: its options chosen from their text, then CheckCfg (tools/app/check.h).
#pragma once

#include <string>

#include "src/bvh.h"
#include "src/rig.h"
#include "src/status.h"
#include "tools/app/check.h"

namespace bvhfit::app {

// What `check` is asked, as text (the command's options, bvhfit::api::CheckOptions).
struct CheckArgs {
  std::string source, target, cfg;   // the paths the report names
  double threshold_deg = 5.0;
  std::string target_up = "auto";    // y | z | auto (app.h TargetAxesFromOption)
  std::string source_pose = "rest";  // of the comparison solve and the measures: rest | frame:N | auto
  bool classic = false;
  std::string scale;             // the measures' apply scale: S | auto; empty: the cfg's comment line, else auto
  std::string floor = "source";  // the measures' floor, as apply: source | none
};

// Chooses the options (`options`, optional: what was chosen, C for the picture) and checks
// `cfg_text` (the cfg file's contents) against the loaded, Y-up source and the rig.
Status CheckLoaded(const CheckArgs& args, const RawBvh& source, const Rig& target, const std::string& cfg_text,
                   CheckReport* report, CheckOptions* options = nullptr);

}  // namespace bvhfit::app
