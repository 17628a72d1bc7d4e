// `bvhfit render` as a function (tools/cli/cmd_render.cpp only parses options), and the
// motion every picture draws (render, `retarget --picture`, `check --picture`): the motion
// the output's writer is given, chosen where apply and retarget choose it.
#pragma once

#include <string>

#include "src/status.h"
#include "tools/app/app_apply.h"
#include "tools/render/render.h"

namespace bvhfit::app {

// The pictures' hook (render::OutputMotion): ChooseFloorAndFeet with these options (as
// apply's and retarget's), so a picture draws the motion written to `out_path`: the floor
// lift and grounding, `--stride`'s root path, `--feet`, `--root-motion`.
render::OutputMotion PictureMotion(const std::string& floor, bool classic, const std::string& feet,
                                   const std::string& root_motion, const std::string& stride,
                                   const std::string& out_path);

// The pictures' per-cell pairs (render::MeasurePairsOf): MeasuredPairsForCfg, the roles the
// mapping gives, so the number under each cell is the summary's measure.
render::MeasurePairsOf PictureMeasurePairs();

// What `render` is asked, as text (the command's options).
struct RenderArgs {
  std::string source;  // .bvh
  std::string second;  // the TARGET rig (with cfg), or a retargeted .bvh output (without)
  std::string cfg;
  std::string output;  // .png or .gif
  std::string frames, view = "front", size, target_up = "auto", scale = "auto", rest = "bind";
  std::string source_up = "auto";
  double fps = 0.0;
  bool fps_given = false;  // --fps appeared (0 is then an error, not "the clip's rate")
  bool classic = false;
  bool mesh = false;
  // After the rotation retarget, as `apply` (its options and defaults; PictureMotion). The
  // motion is the one the target's own format is written with (a .bvh rig: .bvh output).
  std::string floor = ApplyArgs().floor;
  std::string feet = ApplyArgs().feet;
  std::string root_motion = ApplyArgs().root_motion;
  std::string stride = ApplyArgs().stride;
};

// The scene `render` draws for `args` (inputs read, options checked) and how to draw it.
// Errors name the option or file and what was expected.
Status BuildRenderScene(const RenderArgs& args, render::Scene* scene, render::RenderOptions* drawing);

// Writes args.output; prints what was written. Returns kExitOk, or kExitBadInput with no
// output written.
int RunRender(const RenderArgs& args);

}  // namespace bvhfit::app
