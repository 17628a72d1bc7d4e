// apply: option wiring only; the work is in tools/app/app_apply.cpp.
#include <memory>

#include <CLI/CLI.hpp>

#include "tools/app/app_apply.h"
#include "tools/cli/commands.h"

namespace bvhfit::cli {

void RegisterApplyCommand(CLI::App& app) {
  auto args = std::make_shared<app::ApplyArgs>();
  CLI::App* cmd = app.add_subcommand("apply", "retarget a BVH onto a rig with a classic cfg, exactly as Torque's importer");
  cmd->add_option("SOURCE", args->source, "source motion (.bvh, or CMU .amc with --asf)")->required();
  cmd->add_option("--asf", args->asf, "the skeleton of an .amc SOURCE (default: <stem>.asf or <subject>.asf beside it)");
  cmd->add_option("TARGET", args->target, "target rig (.bvh, .gltf, .glb, .vrm, a Torque .dts shape; .fbx, .dae, .x, ... through Assimp)")->required();
  cmd->add_option("--cfg", args->cfg, "the cfg (default: SOURCE's .cfg, else default.cfg beside it)");
  cmd->add_option("-o,--output", args->output,
                  "output .bvh, .gltf, .glb (glTF: the target file plus the motion) , .dsq (a Torque sequence), or onto an Assimp rig .dae/.fbx (a copy of its scene plus the motion)")
      ->required();
  cmd->add_option("--target-up", args->target_up,
                  "y (C = identity), z (Torque's C) or auto (guess from the rig); default: the cfg's recorded C, else auto")
      ->check(CLI::IsMember({"y", "z", "auto"}));
  cmd->add_option("--source-up", args->source_up,
                  "the source's up axis: y, z (turned Y-up first) or auto (head above feet in frame 0, as `info`)")
      ->check(CLI::IsMember({"y", "z", "auto"}))
      ->capture_default_str();
  cmd->add_option("--floor", args->floor, "source (default: the target's feet stand where the source's stand, root height corrected from each side's rest floor) or none (the plain scaled root, as Torque)")
      ->check(CLI::IsMember({"source", "none"}))
      ->capture_default_str();
  cmd->add_option("--scale", args->scale,
                  "target units per source unit, or auto (leg length ratio); default: the cfg's recorded scale, else auto");
  cmd->add_flag("--classic", args->classic, "Torque exactly: do not compose skipped source bones into mapped ones");
  AddFeetOptions(cmd, &args->feet, &args->root_motion, &args->stride);
  const std::map<std::string, RestSource> rests = {{"bind", RestSource::kBind}, {"node", RestSource::kNode}};
  cmd->add_option("--rest", args->rig.rest, "glTF rest pose: bind (inverseBindMatrices, default) or node (TRS)")
      ->transform(CLI::CheckedTransformer(rests, CLI::ignore_case));
  cmd->add_option("--skin", args->rig.skin, "glTF skin index (default: the largest)")->check(CLI::NonNegativeNumber);
  cmd->add_flag("--cyclic", args->cyclic, ".dsq: mark the sequence cyclic (its last frame loops to the first)");
  cmd->add_flag("--blend", args->blend, ".dsq: a blend sequence (keyframes relative to the first frame)");
  cmd->add_option("--torque", args->torque,
                  ".dsq: the Torque engine it is for, tge (TGE/TSE) or t3d (Torque3D, default); both get the same file: DSQ version 24, nodes in the shape's order");
  cmd->callback([args]() { ExitCode() = app::RunApply(*args); });
}

}  // namespace bvhfit::cli
