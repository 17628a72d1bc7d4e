#include "tools/app/app_apply.h"

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <thread>
#include <vector>

#include <fmt/format.h>

#include "cfg/apply.h"
#include "cfg/apply_frames.h"
#include "cfg/cfg.h"
#include "src/asf.h"
#include "src/bvh_axes.h"
#include "src/io.h"
#include "tools/app/app.h"
#include "tools/app/app_feet.h"
#include "tools/app/output.h"
#include "tools/app/output_assimp.h"

namespace bvhfit::app {
namespace {

std::string Lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

std::string FormatC(const Mat3& c) {
  return fmt::format("[[{:g},{:g},{:g}],[{:g},{:g},{:g}],[{:g},{:g},{:g}]]", c(0, 0) + 0.0, c(0, 1) + 0.0,
                     c(0, 2) + 0.0, c(1, 0) + 0.0, c(1, 1) + 0.0, c(1, 2) + 0.0, c(2, 0) + 0.0, c(2, 1) + 0.0,
                     c(2, 2) + 0.0);
}

}  // namespace

Status CheckApplyOutputFormat(const std::string& output) {
  const std::string ext = Lower(std::filesystem::path(output).extension().string());
  if (ext == ".bvh" || ext == ".gltf" || ext == ".glb" || ext == ".dsq" || IsAssimpOutputPath(output)) {
    return Status::Ok();
  }
  return Status::Error(fmt::format(
      "{}: unknown output format '{}'; expected .bvh, .gltf, .glb or .dsq (.dae or .fbx onto an Assimp rig)", output, ext));
}

Status ChooseApplyOptions(const ApplyArgs& args, const RawBvh& source, const Rig& rig, const Cfg& cfg,
                          ApplyOptions* options, std::string* up_note, std::string* scale_note,
                          std::string* floor_note, FeetSetup* feet, TargetMotion* written) {
  CfgProvenance provenance;
  const bool recorded = ParseCfgComment(cfg.comment, &provenance);
  options->classic = args.classic;
  if (args.target_up.empty() && recorded) {
    options->target_from_source_axes = provenance.target_from_source_axes;
    if (up_note) *up_note = "C from the cfg's comment line";
  } else if (Status s = TargetAxesFromOption(args.target_up.empty() ? "auto" : args.target_up, rig,
                                             &options->target_from_source_axes, up_note);
             !s) {
    return s;
  }
  if (args.scale.empty() && recorded) {
    options->scale = provenance.scale;
    if (scale_note) *scale_note = "scale from the cfg's comment line";
  } else if (Status s = ScaleFromOption(args.scale.empty() ? "auto" : args.scale, source, rig, &options->scale, scale_note);
             !s) {
    return s;
  }
  return ChooseFloorAndFeet(args.floor, args.classic, args.feet, args.root_motion, args.stride, args.output, source,
                            rig, cfg, options, floor_note, feet, nullptr, nullptr, written);
}

Status ChooseFloorAndFeet(const std::string& floor, bool classic, const std::string& feet,
                          const std::string& root_motion, const std::string& stride, const std::string& out_path, const RawBvh& source,
                          const Rig& rig, const Cfg& cfg, ApplyOptions* options, std::string* floor_note,
                          FeetSetup* feet_setup, const RigFloor* rig_floor, const SourceFeet* source_feet,
                          TargetMotion* written, const BvhLocalFrames* frames) {
  options->classic = classic;
  if (Status s = FloorFromOption(floor, source, rig, cfg, options, floor_note, rig_floor); !s) return s;
  // After the floor: the foot plan holds feet where the lifted retarget puts them.
  FeetSetup unused;
  FeetSetup* setup = feet_setup ? feet_setup : &unused;
  if (!written) return FeetFromOptions(feet, root_motion, classic, out_path, source, rig, cfg, options, setup, stride,
                                       source_feet);
  // The clip applied once, before the hooks exist: the root path and the foot plan are made
  // from these frames, and the hooks then run on them as ApplyPlannedFrame runs them.
  // On two cores where there are: a retarget's other thread only prepares its measure meanwhile.
  const int threads = static_cast<int>(std::clamp(std::thread::hardware_concurrency(), 1u, 2u));
  if (Status s = ValidateCfg(cfg, source, rig, "cfg"); !s) return s;
  ApplyScratch scratch;
  ApplyAllFrames(MakeApplyPlan(source, rig, cfg, *options), source, &scratch, written, frames, threads);
  if (Status s = FeetFromOptions(feet, root_motion, classic, out_path, source, rig, cfg, options, setup, stride,
                                 source_feet, written);
      !s) {
    return s;
  }
  if (options->after_frame) RunAfterFrame(options->after_frame, &scratch.after_frame_local, written, threads);
  return Status::Ok();
}

Status CheckOutputSuitsRig(const std::string& output, const std::string& target_path, const Rig& rig) {
  const std::string out_ext = Lower(std::filesystem::path(output).extension().string());
  if (IsAssimpOutputPath(output) && rig.format != "assimp") {
    return Status::Error(fmt::format("{}: {} output writes the animation into a copy of the target's scene, which "
                                     "needs a target read through Assimp (.fbx, .dae, ...); {} is a {} rig", output,
                                     out_ext, target_path, rig.format));
  }
  if ((out_ext == ".gltf" || out_ext == ".glb") && rig.format != "gltf") {
    return Status::Error(fmt::format("{}: glTF output adds the animation to a glTF target, but {} is a {} rig; "
                                     "write .bvh{} instead", output, target_path, rig.format,
                                     rig.format == "assimp" ? ", .dae or .fbx" : ""));
  }
  return Status::Ok();
}

Status PrepareApplied(const ApplyArgs& args, const RawBvh& source, const Rig& rig, const Cfg& cfg,
                      const std::string& cfg_name, AppliedOutput* out, TargetMotion* written) {
  if (source.num_frames < 1) return Status::Error(fmt::format("{}: the BVH has no frames to apply", args.source));
  if (Status s = ValidateCfg(cfg, source, rig, cfg_name); !s) return s;
  return ChooseApplyOptions(args, source, rig, cfg, &out->options, &out->up_note, &out->scale_note, &out->floor_note,
                            &out->feet, written);
}

Status WriteApplied(const ApplyArgs& args, const RawBvh& source, const Rig& rig, const Cfg& cfg,
                    const std::string& cfg_name, AppliedOutput* out) {
  namespace fs = std::filesystem;
  if (Status s = CheckApplyOutputFormat(args.output); !s) return s;
  if (Status s = CheckTorqueEngine(args.torque); !s) return s;
  if (source.num_frames < 1) return Status::Error(fmt::format("{}: the BVH has no frames to apply", args.source));
  if (Status s = CheckOutputNotInput(args.output, rig.files); !s) return s;  // the rig's buffers and images
  if (Status s = CheckOutputSuitsRig(args.output, args.target, rig); !s) return s;
  // A clip whose frames fit in memory is applied once: the stride, the feet and the writer
  // read those frames (retarget's rule, app_solve.h SolveArgs::keep_frames_max_bytes).
  constexpr std::int64_t kKeptBytes = std::int64_t{64} << 20;
  TargetMotion motion;
  const bool kept = source.num_frames <= kKeptBytes / static_cast<std::int64_t>(sizeof(Transform)) /
                                              std::max(1, rig.skeleton.size());
  if (Status s = PrepareApplied(args, source, rig, cfg, cfg_name, out, kept ? &motion : nullptr); !s) return s;
  out->animation = args.animation.empty() ? fs::path(args.source).stem().string() : args.animation;
  OutputOptions output_options;
  output_options.dsq_cyclic = args.cyclic;
  output_options.dsq_blend = args.blend;
  if (kept) return WriteTargetMotion(args.output, rig, motion, out->animation, output_options);
  return WriteAppliedMotion(args.output, source, rig, cfg, out->options, out->animation, output_options);
}

namespace {

Status Run(const ApplyArgs& args) {
  if (Status s = CheckApplyOutputFormat(args.output); !s) return s;  // before reading anything
  if (Status s = CheckTorqueEngine(args.torque); !s) return s;
  std::string cfg_path = args.cfg;
  if (cfg_path.empty()) {
    cfg_path = FindCfgForMotion(args.source);
    if (cfg_path.empty()) {
      return Status::Error(fmt::format("{}: no --cfg given and neither <motion>.cfg nor default.cfg beside it; "
                                       "expected a cfg (see `bvhfit solve`)", args.source));
    }
  }
  std::vector<std::string> inputs = {args.source, args.target, cfg_path};
  if (!args.asf.empty()) inputs.push_back(args.asf);
  if (Status s = CheckOutputNotInput(args.output, inputs); !s) return s;

  RawBvh source;
  if (Status s = ReadMotionSource({args.source}, args.asf, &source); !s) return s;
  if (source.num_frames < 1) return Status::Error(fmt::format("{}: the BVH has no frames to apply", args.source));
  std::string source_up_note;
  if (Status s = ApplySourceUp(args.source_up, &source, &source_up_note); !s) return s;
  Rig rig;
  if (Status s = LoadRig(args.target, args.rig, &rig); !s) return s;
  Cfg cfg;
  if (Status s = ReadCfgFile(cfg_path, &cfg); !s) return s;
  AppliedOutput applied;
  if (Status s = WriteApplied(args, source, rig, cfg, cfg_path, &applied); !s) return s;
  const ApplyOptions& options = applied.options;
  const std::string& animation = applied.animation;
  const std::string &up_note = applied.up_note, &scale_note = applied.scale_note, &floor_note = applied.floor_note;

  for (const std::string& w : rig.warnings) std::fprintf(stderr, "bvhfit: warning: %s\n", w.c_str());
  for (const std::string& w : source.warnings) std::fprintf(stderr, "bvhfit: warning: %s\n", w.c_str());
  std::printf("apply: %s (%lld frames, %.6g fps) onto %s (%d nodes, %s rest) with %s (%zu lines)\n", args.source.c_str(),
              static_cast<long long>(source.num_frames), 1.0 / source.frame_time_s, args.target.c_str(),
              rig.skeleton.size(), rig.format == "gltf" ? RestSourceName(rig.rest) : "bvh", cfg_path.c_str(),
              cfg.lines.size());
  std::printf("  source up: %s\n", source_up_note.c_str());
  std::printf("  C = %s (%s)\n", FormatC(options.target_from_source_axes).c_str(), up_note.c_str());
  std::printf("  scale = %.6g (%s)\n", options.scale, scale_note.c_str());
  std::printf("  mode = %s\n", options.classic ? "classic (Torque exactly)" : "composed (skipped source bones folded in)");
  std::printf("  floor: %s\n", floor_note.c_str());
  std::printf("  %s\n", applied.feet.note.c_str());
  std::printf("  wrote %s (animation \"%s\")\n", args.output.c_str(), animation.c_str());
  return Status::Ok();
}

}  // namespace

int RunApply(const ApplyArgs& args) {
  if (Status s = Run(args); !s) return ReportError(s);
  return kExitOk;
}

}  // namespace bvhfit::app
