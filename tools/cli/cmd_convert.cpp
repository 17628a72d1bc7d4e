// convert: option wiring only; the work is in tools/app/app_convert.cpp.
#include <memory>

#include <CLI/CLI.hpp>

#include "tools/app/app_convert.h"
#include "tools/cli/commands.h"

namespace bvhfit::cli {

void RegisterConvertCommand(CLI::App& app) {
  auto args = std::make_shared<app::ConvertArgs>();
  CLI::App* cmd = app.add_subcommand(
      "convert", "convert CMU ASF/AMC (skeleton + motion) to BVH, or a motion to a VRM Animation (-o OUT.vrma)");
  cmd->add_option("IN", args->inputs, "MOTION.amc, or SKELETON.asf MOTION.amc; for .vrma also MOTION.bvh")
      ->required()
      ->expected(1, 2);
  cmd->add_option("--asf", args->asf, "the skeleton (default: <stem>.asf or CMU's <subject>.asf beside the .amc)");
  cmd->add_option("-o,--output", args->output,
                  "output .bvh, or .vrma (VRM Animation: the humanoid bones in the VRM T-pose, for any VRM avatar)")
      ->required();
  cmd->add_option("--source-up", args->source_up,
                  ".vrma: the source's up axis: y, z (turned Y-up first) or auto (head above feet in frame 0)")
      ->check(CLI::IsMember({"y", "z", "auto"}))
      ->capture_default_str();
  cmd->add_option("--metres-per-unit", args->metres_per_unit,
                  ".vrma: metres per source length unit, or auto (the unit of m, dm, cm, mm, inch that makes the hips "
                  "0.6..1.3 m high, else hips at 0.95 m)")
      ->capture_default_str();
  cmd->add_option("--fps", args->fps, "frames per second (AMC files do not say)")
      ->check(CLI::PositiveNumber)->capture_default_str();
  cmd->add_option("--scale", args->scale, "BVH units per ASF length unit")
      ->check(CLI::PositiveNumber)->capture_default_str();
  cmd->add_flag("--cmu-metres", args->cmu_metres, "metres: also multiply by 0.0254 / the ASF's `:units length`");
  cmd->add_option("--decimals", args->decimals, "digits after the point (-1: shortest exact)")
      ->check(CLI::Range(-1, 17))->capture_default_str();
  cmd->callback([args]() { ExitCode() = app::RunConvert(*args); });
}

}  // namespace bvhfit::cli
