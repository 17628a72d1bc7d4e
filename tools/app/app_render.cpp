#include "tools/app/app_render.h"

#include <cstdio>
#include <memory>

#include <fmt/format.h>

#include "cfg/apply.h"
#include "cfg/cfg.h"
#include "src/bvh_axes.h"
#include "src/io.h"
#include "tools/app/app.h"
#include "tools/app/app_feet.h"
#include "tools/app/app_solve.h"

namespace bvhfit::app {
namespace {

// GIF delays are whole 1/100 s and players slow delays under 2/100 s down (the writer
// clamps to 2), so 50 fps is the fastest rate a GIF plays; the slowest, 65535/100 s a
// frame, is far below any use: 0.01 fps (100 s a frame) is the floor.
constexpr double kMinGifFps = 0.01;
constexpr double kMaxGifFps = 50.0;

std::string Lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}
bool EndsWith(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() && s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}
std::string BaseName(const std::string& path) {
  const size_t slash = path.find_last_of('/');
  return slash == std::string::npos ? path : path.substr(slash + 1);
}

Status ParseSize(const std::string& text, int* width, int* height) {
  int w = 0, h = 0;
  char x = 0, extra = 0;
  if (std::sscanf(text.c_str(), "%d%c%d%c", &w, &x, &h, &extra) != 3 || (x != 'x' && x != 'X') || w <= 0 || h <= 0) {
    return Status::Error(fmt::format("--size: expected WxH in pixels (e.g. 1400x560), got '{}'", text));
  }
  *width = w;
  *height = h;
  return Status::Ok();
}

// The options that need no input read: output, frames, view, size, rate, axes.
Status ChoosePictureOptions(const RenderArgs& args, render::PictureOptions* picture) {
  const std::string out_lower = Lower(args.output);
  if (!EndsWith(out_lower, ".png") && !EndsWith(out_lower, ".gif")) {
    return Status::Error(fmt::format("-o {}: expected a file ending in .png or .gif", args.output));
  }
  std::vector<std::string> inputs = {args.source};
  if (!args.second.empty()) inputs.push_back(args.second);
  if (!args.cfg.empty()) inputs.push_back(args.cfg);
  if (Status s = CheckOutputNotInput(args.output, inputs); !s) return s;
  picture->gif = EndsWith(out_lower, ".gif");
  if (args.fps_given && !(args.fps >= kMinGifFps && args.fps <= kMaxGifFps)) {
    return Status::Error(fmt::format(
        "--fps {}: expected a rate from {:g} to {:g} frames per second (GIF delays are whole 1/100 s, and players "
        "slow down delays under 2/100 s)", args.fps, kMinGifFps, kMaxGifFps));
  }
  picture->gif_fps = args.fps_given ? args.fps : 0.0;
  picture->mesh = args.mesh;
  if (args.mesh && args.cfg.empty()) {
    return Status::Error("render --mesh: needs a glTF TARGET rig and --cfg (the mesh is the rig's)");
  }
  if (!args.frames.empty()) {
    if (Status s = render::ParseFrameSelection(args.frames, &picture->frames); !s) return s;
  }
  if (Status s = render::ParseView(args.view, &picture->render.view); !s) return s;
  if (!args.size.empty()) {
    if (Status s = ParseSize(args.size, &picture->render.width_px, &picture->render.height_px); !s) return s;
  }
  if (args.target_up == "y") {
    picture->target_up = render::PictureOptions::TargetUp::kY;
  } else if (args.target_up == "z") {
    picture->target_up = render::PictureOptions::TargetUp::kZ;
  } else if (args.target_up != "auto") {
    return Status::Error(fmt::format("--target-up {}: expected y, z or auto", args.target_up));
  }
  picture->source_name = BaseName(args.source);
  return Status::Ok();
}

// Source + TARGET with the cfg applied as the output is written: C and scale (a bvhfit
// cfg records them; "auto" takes them), then PictureMotion.
Status BuildRetargetPicture(const RenderArgs& args, const RawBvh& source, render::PictureOptions* picture,
                            render::Scene* scene) {
  if (args.second.empty()) return Status::Error("render: --cfg needs a TARGET rig after SOURCE");
  RigLoadOptions rig_options;
  if (!ParseRestSource(args.rest, &rig_options.rest)) {
    return Status::Error("--rest " + args.rest + ": expected bind or node");
  }
  Rig target;
  if (Status s = LoadRig(args.second, rig_options, &target); !s) return s;
  if (Status s = CheckOutputNotInput(args.output, target.files); !s) return s;
  Cfg cfg;
  if (Status s = ReadCfgFile(args.cfg, &cfg); !s) return s;
  // Before anything indexes the skeletons with the cfg's numbers (the floor lift does).
  if (Status s = ValidateCfg(cfg, source, target, args.cfg); !s) return s;
  Mat3 axes;
  if (Status s = TargetAxesFromOption(args.target_up, target, &axes); !s) return s;
  ApplyOptions apply = render::PictureApplyOptions(cfg, source, target, axes);
  if (args.target_up != "auto") apply.target_from_source_axes = axes;
  if (args.scale != "auto") {
    if (Status s = ScaleFromOption(args.scale, source, target, &apply.scale); !s) return s;
  }
  const render::OutputMotion motion =
      PictureMotion(args.floor, args.classic, args.feet, args.root_motion, args.stride, args.second);
  if (Status s = motion(source, target, cfg, &apply); !s) return s;
  picture->target_name = BaseName(args.second);
  picture->cfg_name = args.cfg;
  picture->measure_pairs = PictureMeasurePairs()(BvhSkeleton(source), target.skeleton, cfg);
  return render::BuildRetargetScene(source, target, cfg, apply, *picture, scene);
}

}  // namespace

render::OutputMotion PictureMotion(const std::string& floor, bool classic, const std::string& feet,
                                   const std::string& root_motion, const std::string& stride,
                                   const std::string& out_path) {
  return [=](const RawBvh& source, const Rig& rig, const Cfg& cfg, ApplyOptions* apply) {
    return ChooseFloorAndFeet(floor, classic, feet, root_motion, stride, out_path, source, rig, cfg, apply);
  };
}

render::MeasurePairsOf PictureMeasurePairs() {
  return [](const Skeleton& source, const Skeleton& target, const Cfg& cfg) {
    return MeasuredPairsForCfg(source, target, cfg);
  };
}

Status BuildRenderScene(const RenderArgs& args, render::Scene* scene, render::RenderOptions* drawing) {
  render::PictureOptions picture;
  if (Status s = ChoosePictureOptions(args, &picture); !s) return s;
  RawBvh source;
  if (Status s = ReadBvhFile(args.source, BvhReadOptions{}, &source); !s) return s;
  if (Status s = ApplySourceUp(args.source_up, &source); !s) return s;
  // Planted feet are marked when the source has feet to find; a motion without is drawn as is.
  SourceContacts contacts;
  if (FindSourceContacts(source, FindSourceLegs(source), &contacts).ok()) picture.contacts = &contacts;
  *drawing = picture.render;
  if (!args.cfg.empty()) return BuildRetargetPicture(args, source, &picture, scene);
  if (args.second.empty()) return render::BuildSourceScene(source, picture, scene);
  if (!EndsWith(Lower(args.second), ".bvh")) {
    return Status::Error(fmt::format(
        "{}: expected a retargeted .bvh output, or a TARGET rig together with --cfg FILE", args.second));
  }
  RawBvh output;
  if (Status s = ReadBvhFile(args.second, BvhReadOptions{}, &output); !s) return s;
  picture.target_name = BaseName(args.second);
  return render::BuildOutputScene(source, output, picture, scene);
}

int RunRender(const RenderArgs& args) {
  render::Scene scene;
  render::RenderOptions drawing;
  if (Status s = BuildRenderScene(args, &scene, &drawing); !s) return ReportError(s);
  if (Status s = render::RenderToFile(scene, drawing, args.output); !s) return ReportError(s);
  std::printf("wrote %s (%zu frames)\n", args.output.c_str(), scene.frame_numbers.size());
  return kExitOk;
}

}  // namespace bvhfit::app
