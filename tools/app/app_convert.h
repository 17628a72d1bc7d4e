// The `convert` subcommand as a function: CMU's ASF/AMC pair to a BVH (src/asf.h says how).
#pragma once

#include <string>
#include <vector>

namespace bvhfit::app {

struct ConvertArgs {
  std::vector<std::string> inputs;  // MOTION.amc, or SKELETON.asf MOTION.amc (either order)
  std::string asf;                  // --asf SKELETON.asf (else beside the .amc)
  std::string output;               // OUT.bvh (required; never an input)
  double fps = 120.0;               // AMC has no rate; CMU captured at 120 Hz
  double scale = 1.0;               // BVH units per ASF length unit
  bool cmu_metres = false;          // also apply CMU's 0.0254 / `:units length` (metres out)
  int decimals = 6;                 // digits after the point in the BVH
};
// Prints a one-line summary to stdout; errors to stderr. Returns an exit code (app.h).
int RunConvert(const ConvertArgs& args);

}  // namespace bvhfit::app
