// `bvhfit apply SOURCE.bvh TARGET --cfg FILE -o OUT.{bvh,gltf,glb}` as a function: the
// CLI only parses options (tools/cli/cmd_apply.cpp).
#pragma once

#include <string>

#include "src/rig.h"

namespace bvhfit::app {

struct ApplyArgs {
  std::string source;          // .bvh, or .amc (CMU ASF/AMC, src/asf.h)
  std::string asf;             // --asf SKELETON.asf for an .amc source (else found beside it)
  std::string target;          // .bvh, .gltf, .glb
  std::string cfg;             // empty: Torque's lookup (<motion>.cfg, else default.cfg)
  std::string output;          // .bvh, .gltf, .glb
  // "y", "z", "auto"; empty: the C recorded in a bvhfit cfg's comment line, else auto.
  std::string target_up;
  // "S" or "auto"; empty: the scale recorded in a bvhfit cfg's comment line, else auto.
  std::string scale;
  std::string source_up = "auto";  // y | z | auto (src/bvh_axes.h ApplySourceUp)
  std::string floor = "source";    // source | none (tools/app/app.h FloorFromOption)
  bool classic = false;        // Torque exactly: skipped source bones are not composed
  std::string feet = "none";          // none | plant (tools/app/app_feet.h FeetFromOptions)
  std::string root_motion = "keep";   // keep | in-place | extract (cfg/root_motion.h)
  RigLoadOptions rig;          // --rest, --skin
  bool cyclic = false;         // .dsq output: Torque's Cyclic flag
  bool blend = false;          // .dsq output: Torque's Blend flag
};

// Prints a summary (C, scale and why; frames; output) to stdout, warnings and errors to
// stderr. Returns kExitOk, or kExitBadInput with no output file written.
int RunApply(const ApplyArgs& args);

}  // namespace bvhfit::app
