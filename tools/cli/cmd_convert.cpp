// convert: option wiring only; the work is in tools/app/app_convert.cpp.
#include <memory>

#include <CLI/CLI.hpp>

#include "tools/app/app_convert.h"
#include "tools/cli/commands.h"

namespace bvhfit::cli {

void RegisterConvertCommand(CLI::App& app) {
  auto args = std::make_shared<app::ConvertArgs>();
  CLI::App* cmd = app.add_subcommand("convert", "convert CMU ASF/AMC (skeleton + motion) to BVH");
  cmd->add_option("IN", args->inputs, "MOTION.amc, or SKELETON.asf MOTION.amc")->required()->expected(1, 2);
  cmd->add_option("--asf", args->asf, "the skeleton (default: <stem>.asf or CMU's <subject>.asf beside the .amc)");
  cmd->add_option("-o,--output", args->output, "output .bvh (never an input)")->required();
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
