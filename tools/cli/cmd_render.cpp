// `render`: pictures of a retarget (tools/app/app_render.h). Thin wiring of CLI11 options.
#include <CLI/CLI.hpp>

#include <memory>

#include "tools/app/app_render.h"
#include "tools/cli/commands.h"

namespace bvhfit::cli {

void RegisterRenderCommand(CLI::App& app) {
  auto args = std::make_shared<app::RenderArgs>();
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
  // With --cfg the picture draws the motion `apply` writes: the same options, the same defaults.
  AddFeetOptions(c, &args->feet, &args->root_motion, &args->stride);
  c->add_option("--source-up", args->source_up, "the source's up axis: y, z (turned Y-up first) or auto (head above feet in frame 0, as `info`)")
      ->check(CLI::IsMember({"y", "z", "auto"}))
      ->capture_default_str();
  c->add_option("--rest", args->rest, "glTF rest pose: bind (inverseBindMatrices, default) or node (TRS)")
      ->transform(CLI::IsMember({"bind", "node"}, CLI::ignore_case));
  c->add_flag("--classic", args->classic, "Torque exactly: do not compose skipped source bones into mapped ones");
  c->add_flag("--mesh", args->mesh, "draw the target's skinned mesh (glTF), flat shaded, on its rest floor");
  c->callback([args, fps]() {
    args->fps_given = fps->count() > 0;
    ExitCode() = app::RunRender(*args);
  });
}

}  // namespace bvhfit::cli
