#include "tools/app/app_convert.h"

#include <cmath>
#include <cstdio>

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <filesystem>

#include "src/asf.h"
#include "src/bvh.h"
#include "src/bvh_axes.h"
#include "src/gltf_model.h"
#include "heuristics/mapping.h"
#include "src/io.h"
#include "tools/app/app.h"
#include "tools/app/output_vrma.h"

namespace bvhfit::app {
namespace {

// `--metres-per-unit S|auto` (0 = auto).
Status ParseMetresPerUnit(const std::string& text, double* out) {
  if (text == "auto") {
    *out = 0.0;
    return Status::Ok();
  }
  double v = 0.0;
  if (!ParseBvhNumber(text, &v) || !(v > 0)) {
    return Status::Error(fmt::format("--metres-per-unit {}: expected a positive number or auto", text));
  }
  *out = v;
  return Status::Ok();
}

// SOURCE (.bvh, .amc) to OUT.vrma.
int ConvertToVrma(const ConvertArgs& args, const MotionSourceOptions& source_options) {
  VrmaOptions options;
  if (Status s = ParseMetresPerUnit(args.metres_per_unit, &options.metres_per_unit); !s) return ReportError(s);
  RawBvh bvh;
  if (Status s = ReadMotionSource(args.inputs, args.asf, source_options, &bvh); !s) return ReportError(s);
  std::string source_path = args.inputs.front();  // the motion, not its skeleton
  for (const std::string& in : args.inputs) {
    if (LowerExtension(in) != ".asf") source_path = in;
  }
  if (bvh.joints.empty()) return ReportError(Status::Error(fmt::format("{}: the BVH has no joints", source_path)));
  std::string up_note;
  if (Status s = ApplySourceUp(args.source_up, &bvh, &up_note); !s) return ReportError(s);
  VrmaRig rig;
  if (Status s = BuildVrmaRig(bvh, source_path, options, &rig); !s) return ReportError(s);
  const std::string name = std::filesystem::path(source_path).stem().string();
  if (Status s = WriteVrma(args.output, bvh, rig, name); !s) return ReportError(s);
  std::printf("%s: VRM Animation of %s, %zu humanoid bones, %lld frames at %.6g fps\n", args.output.c_str(),
              source_path.c_str(), rig.bones.size(), static_cast<long long>(bvh.num_frames), 1.0 / bvh.frame_time_s);
  if (!up_note.empty()) std::printf("  %s\n", up_note.c_str());
  std::printf("%s", VrmaSummary(bvh, rig).c_str());
  return kExitOk;
}

}  // namespace

Status RetargetToVrma(const std::vector<std::string>& source, const std::string& asf, const std::string& target,
                      const RigLoadOptions& rig_options, const std::string& source_up, const std::string& output) {
  std::vector<std::string> inputs = source;
  inputs.push_back(target);
  if (!asf.empty()) inputs.push_back(asf);
  if (Status s = CheckOutputNotInput(output, inputs); !s) return s;
  Rig rig;
  if (Status s = LoadRig(target, rig_options, &rig); !s) return s;
  if (Status s = CheckOutputNotInput(output, rig.files); !s) return s;
  VrmaOptions options;
  std::vector<std::string> avatar_labels;
  for (const std::string& label : rig.humanoid_label) {
    const std::string role = RoleOfVrmLabel(label, rig.humanoid_label_source);
    if (role.empty()) continue;
    options.only_roles.push_back(role);
    avatar_labels.push_back(VrmLabelOfRole(role));
  }
  if (options.only_roles.empty()) {
    return Status::Error(fmt::format("{}: a .vrma output is checked against a VRM avatar, but this target has no VRM "
                                     "humanBones; write it with `bvhfit convert SOURCE -o {}`",
                                     target, output));
  }
  RawBvh bvh;
  if (Status s = ReadMotionSource(source, asf, &bvh); !s) return s;
  if (bvh.joints.empty()) return Status::Error(fmt::format("{}: the BVH has no joints", source.front()));
  std::string up_note;
  if (Status s = ApplySourceUp(source_up, &bvh, &up_note); !s) return s;
  VrmaRig vrma;
  if (Status s = BuildVrmaRig(bvh, source.front(), options, &vrma); !s) return s;
  if (Status s = WriteVrma(output, bvh, vrma, std::filesystem::path(source.front()).stem().string()); !s) return s;
  std::printf("%s: VRM Animation of %s for %s (%s), %zu humanoid bones, %lld frames\n", output.c_str(),
              source.front().c_str(), target.c_str(), rig.humanoid_label_source.c_str(), vrma.bones.size(),
              static_cast<long long>(bvh.num_frames));
  if (!up_note.empty()) std::printf("  %s\n", up_note.c_str());
  std::printf("%s", VrmaSummary(bvh, vrma).c_str());
  std::vector<std::string> undriven;
  for (const std::string& label : avatar_labels) {
    bool driven = false;
    for (const VrmaBone& b : vrma.bones) driven = driven || b.label == label;
    if (!driven && label != "leftEye" && label != "rightEye") undriven.push_back(label);
  }
  if (!undriven.empty()) {
    std::printf("  the source has no joint for the avatar's %s (they keep their rest)\n",
                fmt::format("{}", fmt::join(undriven, ", ")).c_str());
  }
  return Status::Ok();
}

int RunConvert(const ConvertArgs& args) {
  // The BVH written must read back: its frame time within the reader's bounds.
  const BvhReadOptions bounds;
  if (!(args.fps > 0) || !std::isfinite(args.fps) || !(1.0 / args.fps >= bounds.min_frame_time_s) ||
      !(1.0 / args.fps <= bounds.max_frame_time_s)) {
    return ReportError(Status::Error(fmt::format("--fps {}: expected a rate from {:g} to {:g} frames per second",
                                                 args.fps, 1.0 / bounds.max_frame_time_s,
                                                 1.0 / bounds.min_frame_time_s)));
  }
  std::vector<std::string> inputs = args.inputs;
  if (!args.asf.empty()) inputs.push_back(args.asf);
  if (Status s = CheckOutputNotInput(args.output, inputs); !s) return ReportError(s);
  const std::string out_ext = LowerExtension(args.output);
  if (out_ext != ".bvh" && out_ext != ".vrma") {
    return ReportError(Status::Error(
        fmt::format("{}: unknown output format '{}'; convert writes .bvh or .vrma", args.output, out_ext)));
  }
  MotionSourceOptions options;
  options.asf.frame_time_s = 1.0 / args.fps;
  options.asf.length_scale = args.scale;
  options.asf.cmu_metres = args.cmu_metres;
  if (out_ext == ".vrma") return ConvertToVrma(args, options);
  RawBvh bvh;
  if (Status s = ReadMotionSource(args.inputs, args.asf, options, &bvh); !s) return ReportError(s);
  AtomicFile file;
  if (Status s = file.Open(args.output); !s) return ReportError(s);
  BvhWriteOptions write;
  write.decimals = args.decimals;
  if (Status s = WriteBvh(bvh, write, file.stream()); !s) {
    return ReportError(Status::Error(fmt::format("{}: {}", args.output, s.message())));
  }
  if (Status s = file.Commit(); !s) return ReportError(s);
  std::printf("%s: %d joints, %lld frames at %.6g fps\n", args.output.c_str(), bvh.num_joints(),
              static_cast<long long>(bvh.num_frames), args.fps);
  return kExitOk;
}

}  // namespace bvhfit::app
