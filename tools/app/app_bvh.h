// The `info`, `clean` and `crop` subcommands as functions (the CLI only parses options).
// Each prints its report to stdout, errors to stderr, and returns an exit code (app.h).
#pragma once

#include <cstdint>
#include <string>

#include "src/bvh.h"
#include "src/bvh_clean.h"
#include "src/rig.h"

namespace bvhfit::app {

// "auto", "add" or "replace".
bool ParsePositionMode(const std::string& text, PositionMode* mode);

// "dir/walk.bvh" + "new" -> "dir/walk.new.bvh" (the extension is kept, the suffix goes before it).
std::string DerivedOutputPath(const std::string& input, const std::string& suffix);

struct InfoArgs {
  std::string path;
  bool json = false;
  // BVH only: also the foot contacts per foot (src/contacts.h; reads every frame, and
  // turns a Z-up source Y-up first as --source-up auto does).
  bool contacts = false;
  PositionMode position_mode = PositionMode::kAuto;  // BVH only
  RigLoadOptions rig;                                // glTF only
  // Print the nodes of the shape Torque builds from the file, with the names a DSQ must use.
  bool torque_names = false;
};
// BVH: joints (index, name, parent, OFFSET, channels, rest world position), frames, frame
// time, duration, up-axis guess, position mode. Other rigs: nodes via LoadRig.
int RunInfo(const InfoArgs& args);

struct CleanArgs {
  std::string input;
  std::string output;  // empty: IN.new.bvh
  BvhCleanOptions clean;
  PositionMode position_mode = PositionMode::kAuto;
};
int RunClean(const CleanArgs& args);

struct CropArgs {
  std::string input;
  std::string output;   // empty: IN.crop.bvh
  std::string frames;   // "A:B"
  int decimals = -1;    // -1: every value exactly as read (shortest round-trip text)
};
int RunCrop(const CropArgs& args);

}  // namespace bvhfit::app
