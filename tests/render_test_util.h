// Decoding helpers for the render tests: PNG through Cairo's reader, GIF through giflib's
// DGifSlurp (both independent of how bvhfit wrote the files), and colour counting.
#pragma once

#include <cairo/cairo.h>
#include <gif_lib.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <string>
#include <utility>
#include <vector>

#include "tools/render/render.h"

namespace bvhfit::render {

struct Image {
  int width = 0, height = 0;
  std::vector<std::uint32_t> pixels;  // 0x00RRGGBB
};

inline cairo_status_t ReadFromString(void* closure, unsigned char* data, unsigned int length) {
  auto* s = static_cast<std::pair<const std::string*, size_t>*>(closure);
  if (s->second + length > s->first->size()) return CAIRO_STATUS_READ_ERROR;
  std::memcpy(data, s->first->data() + s->second, length);
  s->second += length;
  return CAIRO_STATUS_SUCCESS;
}

// Decodes a PNG with Cairo's own reader (independent of how it was written).
inline bool DecodePng(const std::string& bytes, Image* out) {
  std::pair<const std::string*, size_t> closure{&bytes, 0};
  cairo_surface_t* s = cairo_image_surface_create_from_png_stream(ReadFromString, &closure);
  if (cairo_surface_status(s) != CAIRO_STATUS_SUCCESS) {
    cairo_surface_destroy(s);
    return false;
  }
  out->width = cairo_image_surface_get_width(s);
  out->height = cairo_image_surface_get_height(s);
  const int stride = cairo_image_surface_get_stride(s);
  const unsigned char* data = cairo_image_surface_get_data(s);
  out->pixels.resize(static_cast<size_t>(out->width) * out->height);
  for (int y = 0; y < out->height; ++y) {
    std::memcpy(&out->pixels[static_cast<size_t>(y) * out->width], data + static_cast<size_t>(y) * stride,
                4 * out->width);
  }
  cairo_surface_destroy(s);
  return true;
}

inline bool Near(std::uint32_t px, const Rgb& c, int tolerance) {
  const int r = (px >> 16) & 255, g = (px >> 8) & 255, b = px & 255;
  return std::abs(r - static_cast<int>(std::lround(c.r * 255))) <= tolerance &&
         std::abs(g - static_cast<int>(std::lround(c.g * 255))) <= tolerance &&
         std::abs(b - static_cast<int>(std::lround(c.b * 255))) <= tolerance;
}

inline int CountColour(const Image& image, const DrawnTrack& region, const Rgb& c) {
  int n = 0;
  for (int y = static_cast<int>(region.y0); y < static_cast<int>(region.y1); ++y) {
    for (int x = static_cast<int>(region.x0); x < static_cast<int>(region.x1); ++x) {
      if (Near(image.pixels[static_cast<size_t>(y) * image.width + x], c, 6)) ++n;
    }
  }
  return n;
}

struct GifReader {
  const std::string* bytes;
  size_t offset = 0;
};

inline int ReadGif(GifFileType* gif, GifByteType* data, int length) {
  auto* r = static_cast<GifReader*>(gif->UserData);
  const size_t n = std::min<size_t>(length, r->bytes->size() - r->offset);
  std::memcpy(data, r->bytes->data() + r->offset, n);
  r->offset += n;
  return static_cast<int>(n);
}

// Slurps a whole GIF; nullptr on failure. Close with DGifCloseFile.
inline GifFileType* SlurpGif(const std::string& bytes, GifReader* reader) {
  *reader = GifReader{&bytes, 0};
  int error = 0;
  GifFileType* gif = DGifOpen(reader, ReadGif, &error);
  if (!gif) return nullptr;
  if (DGifSlurp(gif) != GIF_OK) {
    DGifCloseFile(gif, &error);
    return nullptr;
  }
  return gif;
}

// The full canvas (palette indices, row-major) after frames 0..k, each drawn in place over
// the previous ones (the disposal bvhfit writes), as a viewer shows frame k.
inline std::vector<GifByteType> CompositeGifFrame(const GifFileType* gif, int k) {
  std::vector<GifByteType> canvas(static_cast<size_t>(gif->SWidth) * gif->SHeight, 0);
  for (int i = 0; i <= k && i < gif->ImageCount; ++i) {
    const GifImageDesc& d = gif->SavedImages[i].ImageDesc;
    for (int y = 0; y < d.Height; ++y) {
      for (int x = 0; x < d.Width; ++x) {
        canvas[static_cast<size_t>(d.Top + y) * gif->SWidth + d.Left + x] =
            gif->SavedImages[i].RasterBits[static_cast<size_t>(y) * d.Width + x];
      }
    }
  }
  return canvas;
}

}  // namespace bvhfit::render
