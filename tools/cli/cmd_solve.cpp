// solve, retarget: option wiring only; the work is in tools/app/app_solve.cpp.
#include <memory>

#include <CLI/CLI.hpp>

#include "tools/app/app_solve.h"
#include "tools/cli/commands.h"

namespace bvhfit::cli {
namespace {

void AddCommonOptions(CLI::App* cmd, app::SolveArgs* args) {
  cmd->add_option("SOURCE", args->source, "source motion (.bvh, or CMU .amc with --asf)")->required();
  cmd->add_option("--asf", args->asf, "the skeleton of an .amc SOURCE (default: <stem>.asf or <subject>.asf beside it)");
  cmd->add_option("TARGET", args->target, "target rig (.bvh, .gltf, .glb)")->required();
  cmd->add_option("--report", args->report, "also write a per-bone JSON report here");
  cmd->add_option("--map", args->map, "mapping overrides: `source_name = target_name` per line");
  cmd->add_option("--source-pose", args->source_pose,
                  "source reference pose: rest (the BVH zero pose, default), frame:N, or auto (the zero pose if it is "
                  "a standing figure, else a frame)");
  cmd->add_option("--target-up", args->target_up, "y (C = identity), z (Torque's C) or auto (guess from the rig)")
      ->check(CLI::IsMember({"y", "z", "auto"}));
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
    cmd->add_option("-o,--output", args->output, "output .bvh, .gltf, .glb (glTF: the target file plus the motion) or .dsq (Torque sequence)")
        ->required();
    cmd->add_option("--scale", args->scale, "target units per source unit, or auto (leg length ratio, default)");
    cmd->add_flag("--classic", args->classic, "Torque exactly: do not compose skipped source bones into mapped ones");
    cmd->callback([args]() { ExitCode() = app::RunRetarget(*args); });
  }
}

}  // namespace bvhfit::cli
