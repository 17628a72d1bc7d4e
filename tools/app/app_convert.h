// The `convert` subcommand as a function: CMU's ASF/AMC pair to a BVH (src/asf.h says how),
// or any motion source (.bvh, .amc) to a VRM Animation (.vrma, tools/app/output_vrma.h).
#pragma once

#include <string>
#include <vector>

#include "src/rig.h"
#include "src/status.h"

namespace bvhfit::app {

struct ConvertArgs {
  std::vector<std::string> inputs;  // MOTION.amc, or SKELETON.asf MOTION.amc (either order)
  std::string asf;                  // --asf SKELETON.asf (else beside the .amc)
  std::string output;               // OUT.bvh or OUT.vrma (required; never an input)
  double fps = 120.0;               // AMC has no rate; CMU captured at 120 Hz
  double scale = 1.0;               // BVH units per ASF length unit
  bool cmu_metres = false;          // also apply CMU's 0.0254 / `:units length` (metres out)
  int decimals = 6;                 // digits after the point in the BVH
  std::string source_up = "auto";   // .vrma: y | z | auto (src/bvh_axes.h ApplySourceUp)
  std::string metres_per_unit = "auto";  // .vrma: S > 0, or auto (VrmaOptions)
};
// Prints a one-line summary to stdout; errors to stderr. Returns an exit code (app.h).
int RunConvert(const ConvertArgs& args);

// `retarget SOURCE AVATAR.vrm -o OUT.vrma`: the VRM Animation of SOURCE (as `convert`), with
// only the humanoid bones the avatar has (its VRM humanBones; a target without them is
// refused), so that it plays on that avatar as the source moves; prints the avatar's bones
// the clip does not drive. No cfg: a VRM Animation needs none. Nothing is written on error.
Status RetargetToVrma(const std::vector<std::string>& source, const std::string& asf, const std::string& target,
                      const RigLoadOptions& rig_options, const std::string& source_up, const std::string& output);

}  // namespace bvhfit::app
