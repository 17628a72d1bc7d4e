// --feet, --root-motion and --stride: option wiring only; the work is in tools/app/app_feet.cpp.
#include <CLI/CLI.hpp>

#include "tools/cli/commands.h"

namespace bvhfit::cli {

void AddFeetOptions(CLI::App* cmd, std::string* feet, std::string* root_motion, std::string* stride) {
  cmd->add_option("--feet", *feet,
                  "follow (default; none with --classic): while the source has a foot planted, two-bone leg IK moves "
                  "the foot as the source's moves (what the root path cannot: two planted feet on hips of other "
                  "widths); plant: holds it still; none: the legs as the rotations put them (never in the cfg, "
                  "follow and plant not with --classic)")
      ->check(CLI::IsMember({"none", "follow", "plant"}));
  cmd->add_option("--root-motion", *root_motion,
                  "keep (default: the hips move as the source's), in-place (horizontal hips motion removed) or "
                  "extract (a root bone at the floor carries the horizontal motion and facing yaw)")
      ->check(CLI::IsMember({"keep", "in-place", "extract"}))
      ->capture_default_str();
  cmd->add_option("--stride", *stride,
                  "feet (default; scaled with --classic): the root's horizontal path moves each foot the source has "
                  "planted as the source's moves (still where it stands still; rotations unchanged, never in the "
                  "cfg), or scaled: the root as the scaled source moves it")
      ->check(CLI::IsMember({"feet", "scaled"}));
}

}  // namespace bvhfit::cli
