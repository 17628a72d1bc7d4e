// info, clean, crop: option wiring only; the work is in tools/app/app_bvh.cpp.
#include <memory>

#include <CLI/CLI.hpp>

#include "tools/app/app.h"
#include "tools/app/app_bvh.h"
#include "tools/cli/commands.h"

namespace bvhfit::cli {
namespace {

const std::map<std::string, PositionMode> kPositionModes = {
    {"auto", PositionMode::kAuto}, {"add", PositionMode::kAdd}, {"replace", PositionMode::kReplace}};

void AddPositionModeOption(CLI::App* cmd, PositionMode* mode) {
  cmd->add_option("--position-mode", *mode,
                  "non-root BVH position channels: auto (detect from the data), add (to OFFSET), replace (OFFSET)")
      ->transform(CLI::CheckedTransformer(kPositionModes, CLI::ignore_case));
}

}  // namespace

void RegisterBvhCommands(CLI::App& app) {
  auto info = std::make_shared<app::InfoArgs>();
  CLI::App* info_cmd = app.add_subcommand("info", "list the joints (cfg indices), frames and frame time of a BVH or rig");
  info_cmd->add_option("FILE", info->path, "a .bvh, .gltf, .glb, .vrm file, or a rig Assimp reads (.fbx, .dae, .x, ...)")->required();
  info_cmd->add_flag("--json", info->json, "print one JSON object");
  info_cmd->add_flag("--contacts", info->contacts,
                     "BVH: also list when each foot (ankle, toe) is planted (reads every frame)");
  AddPositionModeOption(info_cmd, &info->position_mode);
  const std::map<std::string, RestSource> rests = {{"bind", RestSource::kBind}, {"node", RestSource::kNode}};
  info_cmd->add_option("--rest", info->rig.rest, "glTF rest pose: bind (inverseBindMatrices) or node (TRS)")
      ->transform(CLI::CheckedTransformer(rests, CLI::ignore_case));
  info_cmd->add_option("--skin", info->rig.skin, "glTF skin index (default: the largest)");
  info_cmd->add_flag("--torque-names", info->torque_names,
                     "list the nodes of the shape Torque builds from the file, under the names a .dsq uses");
  info_cmd->callback([info]() { ExitCode() = app::RunInfo(*info); });

  auto clean = std::make_shared<app::CleanArgs>();
  CLI::App* clean_cmd = app.add_subcommand("clean", "tidy a BVH without changing its world motion (writes IN.new.bvh)");
  clean_cmd->add_option("IN", clean->input, "input .bvh")->required();
  clean_cmd->add_option("-o,--output", clean->output, "output .bvh (default IN.new.bvh; never IN)");
  clean_cmd->add_option("--decimals", clean->clean.decimals, "digits after the point")
      ->check(CLI::Range(0, 17))->capture_default_str();
  clean_cmd->add_option("--epsilon", clean->clean.epsilon, "values with |v| < epsilon become 0")
      ->check(CLI::NonNegativeNumber)->capture_default_str();
  clean_cmd->add_flag("--keep-positions", clean->clean.keep_positions, "keep position channels on non-root joints");
  AddPositionModeOption(clean_cmd, &clean->position_mode);
  clean_cmd->callback([clean]() { ExitCode() = app::RunClean(*clean); });

  auto crop = std::make_shared<app::CropArgs>();
  CLI::App* crop_cmd = app.add_subcommand("crop", "keep frames A..B (0-based, inclusive) of a BVH");
  crop_cmd->add_option("IN", crop->input, "input .bvh")->required();
  crop_cmd->add_option("--frames", crop->frames, "A:B, 0-based and inclusive (A: or :B leave an end open)")->required();
  crop_cmd->add_option("-o,--output", crop->output, "output .bvh (default IN.crop.bvh; never IN)");
  crop_cmd->add_option("--decimals", crop->decimals, "digits after the point (default: values exactly as read)")
      ->check(CLI::Range(-1, 17));
  crop_cmd->callback([crop]() { ExitCode() = app::RunCrop(*crop); });
}

}  // namespace bvhfit::cli
