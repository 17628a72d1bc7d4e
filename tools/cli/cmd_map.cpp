// map: option wiring only; the work is in tools/app/app_map.cpp.
#include <map>
#include <memory>

#include <CLI/CLI.hpp>

#include "tools/app/app_map.h"
#include "tools/cli/commands.h"

namespace bvhfit::cli {

void RegisterMapCommand(CLI::App& app) {
  auto args = std::make_shared<app::MapArgs>();
  CLI::App* cmd = app.add_subcommand("map", "guess which source bone drives which target node (names + topology)");
  cmd->add_option("SOURCE", args->source, "source .bvh, .gltf or .glb")->required();
  cmd->add_option("TARGET", args->target, "target .bvh, .gltf, .glb, .vrm, Torque .dts, or through Assimp .fbx, .dae, .x, ...")->required();
  cmd->add_flag("--json", args->json, "print one JSON object instead of the table");
  cmd->add_option("--map", args->overrides, "override file: 'source_name = target_name' per line, '#' comments");
  const std::map<std::string, RestSource> rests = {{"bind", RestSource::kBind}, {"node", RestSource::kNode}};
  cmd->add_option("--rest", args->rig.rest, "glTF rest pose: bind (inverseBindMatrices) or node (TRS)")
      ->transform(CLI::CheckedTransformer(rests, CLI::ignore_case));
  cmd->callback([args]() { ExitCode() = app::RunMap(*args); });
}

}  // namespace bvhfit::cli
