// `render`: pictures of a retarget (tools/render/render.h). Thin wiring of CLI11 options.
#include <CLI/CLI.hpp>

#include <cstdio>
#include <memory>
#include <string>

#include <fmt/format.h>

#include "cfg/apply.h"
#include "cfg/cfg.h"
#include "src/bvh_axes.h"
#include "src/io.h"
#include "tools/app/app.h"
#include "tools/app/app_feet.h"
#include "tools/app/app_solve.h"
#include "tools/app/batch.h"
#include "tools/cli/commands.h"
#include "tools/render/render.h"

namespace bvhfit::cli {
namespace {

struct RenderArgs {
  std::string source, second, cfg, output;
  std::string frames, view = "front", size, target_up = "auto", scale = "auto", rest = "bind";
  std::string floor = "source";  // as `apply --floor` (tools/app/app.h FloorFromOption)
  std::string source_up = "auto";
  double fps = 0.0;
  bool fps_given = false;  // --fps appeared (0 is then an error, not "the clip's rate")
  bool classic = false;
  bool mesh = false;
};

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

int RunRender(const RenderArgs& args) {
  const std::string out_lower = Lower(args.output);
  if (!EndsWith(out_lower, ".png") && !EndsWith(out_lower, ".gif")) {
    return app::ReportError(Status::Error(fmt::format("-o {}: expected a file ending in .png or .gif", args.output)));
  }
  std::vector<std::string> inputs = {args.source};
  if (!args.second.empty()) inputs.push_back(args.second);
  if (!args.cfg.empty()) inputs.push_back(args.cfg);
  if (Status s = CheckOutputNotInput(args.output, inputs); !s) return app::ReportError(s);

  render::PictureOptions picture;
  picture.gif = EndsWith(out_lower, ".gif");
  if (args.fps_given && !(args.fps >= kMinGifFps && args.fps <= kMaxGifFps)) {
    return app::ReportError(Status::Error(fmt::format(
        "--fps {}: expected a rate from {:g} to {:g} frames per second (GIF delays are whole 1/100 s, and players "
        "slow down delays under 2/100 s)", args.fps, kMinGifFps, kMaxGifFps)));
  }
  picture.gif_fps = args.fps_given ? args.fps : 0.0;
  picture.mesh = args.mesh;
  if (args.mesh && args.cfg.empty()) {
    return app::ReportError(Status::Error("render --mesh: needs a glTF TARGET rig and --cfg (the mesh is the rig's)"));
  }
  if (!args.frames.empty()) {
    if (Status s = render::ParseFrameSelection(args.frames, &picture.frames); !s) return app::ReportError(s);
  }
  if (Status s = render::ParseView(args.view, &picture.render.view); !s) return app::ReportError(s);
  if (!args.size.empty()) {
    if (Status s = ParseSize(args.size, &picture.render.width_px, &picture.render.height_px); !s) {
      return app::ReportError(s);
    }
  }
  if (args.target_up == "y") {
    picture.target_up = render::PictureOptions::TargetUp::kY;
  } else if (args.target_up == "z") {
    picture.target_up = render::PictureOptions::TargetUp::kZ;
  } else if (args.target_up != "auto") {
    return app::ReportError(Status::Error(fmt::format("--target-up {}: expected y, z or auto", args.target_up)));
  }
  picture.source_name = BaseName(args.source);

  RawBvh source;
  if (Status s = ReadBvhFile(args.source, BvhReadOptions{}, &source); !s) return app::ReportError(s);
  if (Status s = ApplySourceUp(args.source_up, &source); !s) return app::ReportError(s);
  // Planted feet are marked when the source has feet to find; a motion without is drawn as is.
  SourceContacts contacts;
  if (app::FindSourceContacts(source, app::FindSourceLegs(source), &contacts).ok()) picture.contacts = &contacts;

  render::Scene scene;
  if (!args.cfg.empty()) {
    if (args.second.empty()) return app::ReportError(Status::Error("render: --cfg needs a TARGET rig after SOURCE"));
    RigLoadOptions rig_options;
    if (!ParseRestSource(args.rest, &rig_options.rest)) {
      return app::ReportError(Status::Error("--rest " + args.rest + ": expected bind or node"));
    }
    Rig target;
    if (Status s = LoadRig(args.second, rig_options, &target); !s) return app::ReportError(s);
    if (Status s = CheckOutputNotInput(args.output, target.files); !s) return app::ReportError(s);
    Cfg cfg;
    if (Status s = ReadCfgFile(args.cfg, &cfg); !s) return app::ReportError(s);
    // Before anything indexes the skeletons with the cfg's numbers (the floor lift does).
    if (Status s = ValidateCfg(cfg, source, target, args.cfg); !s) return app::ReportError(s);
    // A cfg bvhfit wrote records the C and scale its numbers assume; "auto" takes them.
    Mat3 axes;
    if (Status s = app::TargetAxesFromOption(args.target_up, target, &axes); !s) return app::ReportError(s);
    ApplyOptions apply = render::PictureApplyOptions(cfg, source, target, axes);
    if (args.target_up != "auto") apply.target_from_source_axes = axes;
    if (args.scale != "auto") {
      if (Status s = app::ScaleFromOption(args.scale, source, target, &apply.scale); !s) return app::ReportError(s);
    }
    apply.classic = args.classic;
    // The same lift `apply` gives its output, so the picture shows what is written.
    if (Status s = app::FloorFromOption(args.floor, source, target, cfg, &apply); !s) return app::ReportError(s);
    picture.target_name = BaseName(args.second);
    picture.cfg_name = args.cfg;
    picture.measure_pairs = app::MeasuredPairsForCfg(BvhSkeleton(source), target.skeleton, cfg);
    if (Status s = render::BuildRetargetScene(source, target, cfg, apply, picture, &scene); !s) {
      return app::ReportError(s);
    }
  } else if (!args.second.empty()) {
    if (!EndsWith(Lower(args.second), ".bvh")) {
      return app::ReportError(Status::Error(fmt::format(
          "{}: expected a retargeted .bvh output, or a TARGET rig together with --cfg FILE", args.second)));
    }
    RawBvh output;
    if (Status s = ReadBvhFile(args.second, BvhReadOptions{}, &output); !s) return app::ReportError(s);
    picture.target_name = BaseName(args.second);
    if (Status s = render::BuildOutputScene(source, output, picture, &scene); !s) return app::ReportError(s);
  } else {
    if (Status s = render::BuildSourceScene(source, picture, &scene); !s) return app::ReportError(s);
  }
  if (Status s = render::RenderToFile(scene, picture.render, args.output); !s) return app::ReportError(s);
  std::printf("wrote %s (%zu frames)\n", args.output.c_str(), scene.frame_numbers.size());
  return app::kExitOk;
}

}  // namespace

void RegisterRenderCommand(CLI::App& app) {
  auto args = std::make_shared<RenderArgs>();
  CLI::App* c = app.add_subcommand(
      "render", "Draw source and retargeted target side by side: a PNG contact sheet or a looping GIF");
  c->add_option("SOURCE", args->source, "source motion (.bvh)")->required();
  c->add_option("TARGET", args->second,
                "target rig (.bvh, .gltf, .glb, .fbx, .dae, ...) with --cfg, or a retargeted .bvh output without it");
  c->add_option("--cfg", args->cfg, "apply this cfg to SOURCE on TARGET and draw both");
  c->add_option("-o,--output", args->output, "OUT.png (contact sheet) or OUT.gif (animation)")->required();
  c->add_option("--frames", args->frames, "A:B:STEP, frames A, A+STEP, ... < B (default: 8 across / ~25 fps)");
  c->add_option("--view", args->view, "front, side, top or three-quarter")->capture_default_str();
  c->add_option("--size", args->size, "WxH in pixels (default 1400x560 PNG, 720x400 GIF)");
  CLI::Option* fps = c->add_option("--fps", args->fps, "GIF playback rate, 0.01..50 (default: the clip's, per sampled frame)");
  c->add_option("--target-up", args->target_up, "y, z (Torque) or auto")->capture_default_str();
  c->add_option("--scale", args->scale, "target units per source unit, or auto")->capture_default_str();
  c->add_option("--floor", args->floor, "with --cfg: source (default: the root lifted as `apply` lifts it, so the feet stand where the source's stand) or none (the plain scaled root)")
      ->check(CLI::IsMember({"source", "none"}))
      ->capture_default_str();
  c->add_option("--source-up", args->source_up, "the source's up axis: y, z (turned Y-up first) or auto (head above feet in frame 0, as `info`)")
      ->check(CLI::IsMember({"y", "z", "auto"}))
      ->capture_default_str();
  c->add_option("--rest", args->rest, "glTF rest pose: bind (inverseBindMatrices, default) or node (TRS)")
      ->transform(CLI::IsMember({"bind", "node"}, CLI::ignore_case));
  c->add_flag("--classic", args->classic, "Torque exactly: do not compose skipped source bones into mapped ones");
  c->add_flag("--mesh", args->mesh, "draw the target's skinned mesh (glTF), flat shaded, on its rest floor");
  c->callback([args, fps]() {
    args->fps_given = fps->count() > 0;
    ExitCode() = RunRender(*args);
  });
}

}  // namespace bvhfit::cli
