// solve, retarget: option wiring only; the work is in tools/app/app_solve.cpp.
#include <memory>

#include <CLI/CLI.hpp>

#include "tools/app/app.h"
#include "tools/app/app_render.h"
#include "tools/app/app_solve.h"
#include "tools/cli/commands.h"
#include "tools/render/render.h"

namespace bvhfit::cli {
namespace {

void AddCommonOptions(CLI::App* cmd, app::SolveArgs* args) {
  cmd->add_option("SOURCE", args->source, "source motion (.bvh, or CMU .amc with --asf)")->required();
  cmd->add_option("--asf", args->asf, "the skeleton of an .amc SOURCE (default: <stem>.asf or <subject>.asf beside it)");
  cmd->add_option("TARGET", args->target, "target rig (.bvh, .gltf, .glb, .vrm, a Torque .dts shape; .fbx, .dae, .x, ... through Assimp)")->required();
  cmd->add_option("--report", args->report, "also write a per-bone JSON report here");
  cmd->add_option("--map", args->map, "mapping overrides: `source_name = target_name` per line");
  cmd->add_option("--source-pose", args->source_pose,
                  "source reference pose: rest (the BVH zero pose, default), frame:N, or auto (the zero pose if it is "
                  "a standing figure, else a frame)");
  cmd->add_option("--target-up", args->target_up, "y (C = identity), z (Torque's C) or auto (guess from the rig)")
      ->check(CLI::IsMember({"y", "z", "auto"}));
  cmd->add_option("--source-up", args->source_up,
                  "the source's up axis: y, z (turned Y-up first) or auto (head above feet in frame 0, as `info`)")
      ->check(CLI::IsMember({"y", "z", "auto"}))
      ->capture_default_str();
  const std::map<std::string, RestSource> rests = {{"bind", RestSource::kBind}, {"node", RestSource::kNode}};
  cmd->add_option("--rest", args->rig.rest, "glTF rest pose: bind (inverseBindMatrices, default) or node (TRS)")
      ->transform(CLI::CheckedTransformer(rests, CLI::ignore_case));
  cmd->add_option("--skin", args->rig.skin, "glTF skin index (default: the largest)")->check(CLI::NonNegativeNumber);
}

}  // namespace

void RegisterSolveCommands(CLI::App& app) {
  {
    auto args = std::make_shared<app::SolveArgs>();
    CLI::App* cmd = app.add_subcommand("solve", "fit the classic cfg that retargets SOURCE onto TARGET");
    AddCommonOptions(cmd, args.get());
    cmd->add_option("-o,--output", args->output, "the cfg to write (.cfg)")->required();
    cmd->add_option("--scale", args->scale, "recorded in the cfg: target units per source unit, or auto");
    cmd->callback([args]() { ExitCode() = app::RunSolve(*args); });
  }
  {
    auto args = std::make_shared<app::SolveArgs>();
    CLI::App* cmd = app.add_subcommand("retarget", "map + solve + apply: SOURCE's motion on TARGET, and OUT.cfg beside OUT");
    AddCommonOptions(cmd, args.get());
    cmd->add_option("-o,--output", args->output, "output .bvh, .gltf, .glb (glTF: the target file plus the motion), .dsq (Torque sequence), "
                    ".vrma (VRM Animation for a VRM TARGET, its bones only; no cfg), or onto an Assimp rig .dae/.fbx (a copy "
                    "of its scene plus the motion)")
        ->required();
    cmd->add_option("--scale", args->scale, "target units per source unit, or auto (leg length ratio, default)");
    cmd->add_flag("--classic", args->classic, "Torque exactly: do not compose skipped source bones into mapped ones");
    cmd->add_option("--torque", args->torque,
                    ".dsq: the Torque engine it is for, tge (TGE/TSE) or t3d (Torque3D, default); both get the same file: DSQ version 24, nodes in the shape's order");
    cmd->add_option("--floor", args->floor, "source (default: the target's feet stand where the source's stand, root height corrected from each side's rest floor) or none (the plain scaled root, as Torque)")
        ->check(CLI::IsMember({"source", "none"}))
        ->capture_default_str();
    AddFeetOptions(cmd, &args->feet, &args->root_motion, &args->stride);
    // --picture: a by-product drawn from the written cfg (tools/render/render.h); its path is
    // checked before any work so a bad one writes nothing.
    auto picture = std::make_shared<std::string>();
    cmd->add_option("--picture", *picture, "also write a contact sheet of source and result (OUT.png or .gif)");
    cmd->callback([args, picture]() {
      const std::string cfg_path = app::CfgPathBeside(args->output);
      if (!picture->empty()) {
        const Status s = render::CheckPicturePath(*picture, {args->source, args->target, args->output, cfg_path});
        if (!s) return void(ExitCode() = app::ReportError(s));
      }
      ExitCode() = app::RunRetarget(*args);
      if (ExitCode() != 0 || picture->empty()) return;
      // The motion retarget wrote: its own floor, feet, stride and root-motion options.
      const Status s = render::WriteRetargetPictureFromFiles(
          *picture, args->source, args->target, args->rig, cfg_path, args->classic, args->source_up,
          app::PictureMotion(args->floor, args->classic, args->feet, args->root_motion, args->stride, args->output),
          app::PictureMeasurePairs());
      if (!s) ExitCode() = app::ReportError(s);
    });
  }
}

}  // namespace bvhfit::cli
