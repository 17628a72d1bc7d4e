// `check` (is a hand-tuned cfg right?) and `batch` (retarget a library of clips).
// Thin wiring of CLI11 options onto tools/app/check.h and tools/app/batch.h.
#include <CLI/CLI.hpp>

#include <cstdio>
#include <memory>

#include "src/io.h"
#include "tools/app/app.h"
#include "tools/app/app_check.h"
#include "tools/app/app_render.h"
#include "tools/app/app_solve.h"
#include "tools/app/batch.h"
#include "tools/app/check.h"
#include "tools/cli/commands.h"
#include "tools/render/render.h"

namespace bvhfit::cli {
namespace {

struct CheckArgs {
  app::CheckArgs check;  // source, target, cfg, threshold, target up, source pose, classic
  bool json = false;
  std::string source_up = "auto";
  std::string rest = "bind";
  std::string picture;  // --picture: the cfg applied as it is (tools/render/render.h)
};

int RunCheck(const CheckArgs& cli) {
  const app::CheckArgs& args = cli.check;
  if (!cli.picture.empty()) {
    if (Status s = render::CheckPicturePath(cli.picture, {args.source, args.target, args.cfg}); !s) {
      return app::ReportError(s);
    }
  }
  RigLoadOptions rig_options;
  if (!ParseRestSource(cli.rest, &rig_options.rest)) {
    return app::ReportError(Status::Error("--rest " + cli.rest + ": expected bind or node"));
  }
  RawBvh source;  // as solve and bvhfit::api::LoadSource read it
  std::string source_up_note;
  if (Status s = app::LoadSolveSource(args.source, "", cli.source_up, &source, &source_up_note); !s) {
    return app::ReportError(s);
  }
  Rig target;
  if (Status s = LoadRig(args.target, rig_options, &target); !s) return app::ReportError(s);
  if (!cli.picture.empty()) {
    if (Status s = CheckOutputNotInput(cli.picture, target.files); !s) return app::ReportError(s);
  }
  std::string cfg_text;
  if (Status s = ReadFileToString(args.cfg, &cfg_text); !s) return app::ReportError(s);
  app::CheckReport report;
  app::CheckOptions options;
  if (Status s = app::CheckLoaded(args, source, target, cfg_text, &report, &options); !s) return app::ReportError(s);
  const std::string text = cli.json ? app::CheckReportToJson(report) : app::FormatCheckTable(report);
  std::fwrite(text.data(), 1, text.size(), stdout);
  // Bad input (exit 2) is an error like any command's: on stderr as well, where scripts look.
  for (const app::CheckProblem& p : report.problems) {
    if (p.bad_input) std::fprintf(stderr, "bvhfit: %s\n", p.message.c_str());
  }
  if (!cli.picture.empty() && !report.HasBadInput()) {  // a cfg `apply` refuses has no picture
    // The motion `apply` writes with check's --floor and apply's defaults for the rest.
    const app::ApplyArgs defaults;
    const render::OutputMotion motion = app::PictureMotion(args.floor, args.classic, defaults.feet,
                                                           defaults.root_motion, defaults.stride, args.target);
    if (Status s = render::WriteRetargetPictureFromCfgText(cli.picture, source, target, cfg_text, args.cfg,
                                                           options.target_from_source_axes, args.classic, args.source,
                                                           motion, app::PictureMeasurePairs());
        !s) {
      return app::ReportError(s);
    }
  }
  return app::CheckExitCode(report);
}

struct BatchArgs {
  app::BatchOptions options;
  std::string shard;
  std::string progress = "auto";
  std::vector<std::string> merge_reports;
};

int RunBatchCommand(BatchArgs& args) {
  if (!args.merge_reports.empty()) {
    if (args.options.output_dir.empty()) return app::ReportError(Status::Error("--merge-reports needs -o MERGED.json"));
    if (Status s = CheckOutputNotInput(args.options.output_dir, args.merge_reports); !s) return app::ReportError(s);
    app::BatchReport merged;
    if (Status s = app::MergeBatchReports(args.merge_reports, &merged); !s) return app::ReportError(s);
    if (Status s = WriteFileAtomic(args.options.output_dir, app::BatchReportToJson(merged)); !s) {
      return app::ReportError(s);
    }
    const std::string summary = app::FormatBatchSummary(merged);
    std::fwrite(summary.data(), 1, summary.size(), stdout);
    return merged.Count("failed") > 0 ? app::kExitCheckFailed : app::kExitOk;
  }
  if (args.options.inputs.empty()) return app::ReportError(Status::Error("batch: give INPUTS (files or folders)"));
  if (!args.shard.empty()) {
    if (Status s = app::ParseShard(args.shard, &args.options.shard); !s) return app::ReportError(s);
  }
  if (args.progress == "auto") {
    args.options.driver.progress = app::ProgressStyle::kAuto;
  } else if (args.progress == "bar") {
    args.options.driver.progress = app::ProgressStyle::kBar;
  } else if (args.progress == "lines") {
    args.options.driver.progress = app::ProgressStyle::kLines;
  } else if (args.progress == "none") {
    args.options.driver.progress = app::ProgressStyle::kQuiet;
  } else {
    return app::ReportError(Status::Error("--progress " + args.progress + ": expected auto, bar, lines or none"));
  }
  app::BatchReport report;
  app::PrepareHeapForCommand();  // the command's process, not RunBatch's callers (DEVELOPERS.md)
  if (Status s = app::RunBatch(args.options, &report); !s) return app::ReportError(s);
  const std::string summary = app::FormatBatchSummary(report);
  std::fwrite(summary.data(), 1, summary.size(), stdout);
  return report.Count("failed") > 0 ? app::kExitCheckFailed : app::kExitOk;
}

}  // namespace

void RegisterCheckBatchCommands(CLI::App& app) {
  auto check = std::make_shared<CheckArgs>();
  CLI::App* c = app.add_subcommand("check", "Measure how wrong each line of a (hand-tuned) cfg is");
  c->add_option("SOURCE", check->check.source, "source motion (.bvh)")->required();
  c->add_option("TARGET", check->check.target, "target rig (.bvh, .gltf, .glb, .vrm, a Torque .dts shape; .fbx, .dae, .x, ... through Assimp)")->required();
  c->add_option("--cfg", check->check.cfg, "the cfg to check")->required();
  c->add_option("--threshold", check->check.threshold_deg, "degrees: a line's own mean limb error above this fails")->capture_default_str();
  c->add_flag("--json", check->json, "print the per-line table as JSON");
  c->add_option("--target-up", check->check.target_up, "y, z (Torque) or auto")->capture_default_str();
  c->add_option("--source-up", check->source_up, "the source's up axis: y, z (turned Y-up first) or auto (head above feet in frame 0, as `info`)")
      ->check(CLI::IsMember({"y", "z", "auto"}))
      ->capture_default_str();
  c->add_option("--rest", check->rest, "glTF rest pose: bind (inverseBindMatrices, default) or node (TRS)")
      ->transform(CLI::IsMember({"bind", "node"}, CLI::ignore_case));
  c->add_option("--source-pose", check->check.source_pose, "reference pose of the comparison solve and the measures: rest (as solve and retarget), frame:N, auto")
      ->capture_default_str();
  c->add_flag("--classic", check->check.classic, "Torque exactly: do not compose skipped source bones into mapped ones");
  c->add_option("--scale", check->check.scale,
                "the retarget measures (floor, feet) apply the cfg with this scale: S or auto (default: the cfg's comment line, else auto)");
  c->add_option("--floor", check->check.floor,
                "the retarget measures apply the cfg with this floor, as apply: source (default) or none; they never change the exit code")
      ->check(CLI::IsMember({"source", "none"}))
      ->capture_default_str();
  c->add_option("--picture", check->picture, "also write a contact sheet of source and target (OUT.png or .gif)");
  c->callback([check]() { ExitCode() = RunCheck(*check); });

  auto batch = std::make_shared<BatchArgs>();
  CLI::App* b = app.add_subcommand("batch", "Retarget folders of clips onto one or more rigs (see docs/batch.md)");
  b->add_option("INPUTS", batch->options.inputs, "BVH files and folders (searched recursively)");
  b->add_option("--target", batch->options.targets, "target rig; repeat for several (OUTDIR/<rig>/...)");
  b->add_option("-o,--output", batch->options.output_dir, "output folder (with --merge-reports: the merged file)")
      ->required();
  b->add_option("--jobs", batch->options.driver.jobs, "worker threads (default: all cores)");
  b->add_option("--format", batch->options.format, "glb, bvh or dsq (Torque sequence) (default: glb for glTF targets, else bvh)");
  b->add_option("--torque", batch->options.torque,
                ".dsq: the Torque engine it is for, tge (TGE/TSE) or t3d (Torque3D, default); both get the same file: DSQ version 24, nodes in the shape's order");
  b->add_flag("--resume", batch->options.resume, "skip clips whose output is already complete");
  b->add_option("--shard", batch->shard, "I/N: process only shard I (0-based) of N");
  b->add_option("--merge-reports", batch->merge_reports, "join shard reports into -o MERGED.json")->expected(-1);
  b->add_option("--target-up", batch->options.target_up, "y, z (Torque) or auto")->capture_default_str();
  b->add_option("--source-up", batch->options.source_up, "the source's up axis: y, z (turned Y-up first) or auto (head above feet in frame 0, as `info`)")
      ->check(CLI::IsMember({"y", "z", "auto"}))
      ->capture_default_str();
  b->add_option("--floor", batch->options.floor, "source (default: the target's feet stand where the source's stand, root height corrected from each side's rest floor) or none (the plain scaled root, as Torque)")
      ->check(CLI::IsMember({"source", "none"}))
      ->capture_default_str();
  AddFeetOptions(b, &batch->options.feet, &batch->options.root_motion, &batch->options.stride);
  b->add_option("--scale", batch->options.scale, "target units per source unit, or auto")->capture_default_str();
  b->add_option("--rest", batch->options.rest, "glTF rest pose: bind (inverseBindMatrices, default) or node (TRS)")
      ->transform(CLI::IsMember({"bind", "node"}, CLI::ignore_case));
  b->add_option("--progress", batch->progress, "auto (bar on a terminal), bar, lines or none")->capture_default_str();
  b->callback([batch]() { ExitCode() = RunBatchCommand(*batch); });
}

}  // namespace bvhfit::cli
