// The entry point of libbvhfit_draw.so (src/module.h), the only symbol it exports.
#include "tools/render/draw_module.h"

#include "tools/render/draw/draw_internal.h"

namespace {

constexpr bvhfit::render::DrawModule kDrawModule{{bvhfit::kModuleAbi, sizeof(bvhfit::render::DrawModule)},
                                                 &bvhfit::render::internal::DrawPngToBytes,
                                                 &bvhfit::render::internal::DrawGifToBytes};

}  // namespace

extern "C" __attribute__((visibility("default"))) const void* bvhfit_draw_module() { return &kDrawModule; }
