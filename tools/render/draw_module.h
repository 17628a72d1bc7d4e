// The interface of libbvhfit_draw.so (src/module.h): the PNG and GIF rasterisers, with
// Cairo and giflib linked into the module only. render.h's RenderPngToBytes and
// RenderGifToBytes call through it.
#pragma once

#include <string>

#include "src/module.h"
#include "tools/render/render.h"

namespace bvhfit::render {

struct DrawModule {
  ModuleAbi abi;
  Status (*png)(const Scene& scene, const RenderOptions& options, std::string* png_bytes, DrawnGeometry* geometry);
  Status (*gif)(const Scene& scene, const RenderOptions& options, std::string* gif_bytes, DrawnGeometry* geometry);
};
constexpr const char* kDrawModuleFile = "libbvhfit_draw.so";
constexpr const char* kDrawFactory = "bvhfit_draw_module";

}  // namespace bvhfit::render
