// The looping GIF: each frame drawn with Cairo, mapped onto a fixed palette and encoded
// with giflib (LZW, NETSCAPE2.0 loop extension, per-frame delay).
//
// Palette: the picture uses few inks (text, grid, ground, rules, three side colours) on a
// white background, and anti-aliasing only blends an ink with the background (or with a
// neighbouring ink). So the palette is, per ink, a ramp of blends from white to that ink;
// a pixel maps to the nearest entry through a 32x32x32 lookup table built once.
#include <cairo.h>
#include <gif_lib.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "tools/render/render.h"
#include "tools/render/mesh.h"
#include "tools/render/draw/draw_internal.h"

namespace bvhfit::render {
namespace {

using internal::DrawText;

// 8 inks x 16 levels + white leave 127 entries for the shades of skinned meshes.
constexpr int kLevelsPerInk = 16;
constexpr int kMeshColours = 7, kShadesPerMeshColour = 18;

struct Palette {
  std::vector<std::array<std::uint8_t, 3>> colours;  // at most 256 entries
  std::vector<std::uint8_t> lut;                     // 32^3, index by 5-bit r,g,b
};

// The inks' ramps, then (for `render --mesh`) a ramp of flat-shading levels for each of up
// to kMeshColours distinct material colours, so a mesh keeps its colours in the GIF.
Palette BuildPalette(const Scene& scene) {
  const Rgb inks[] = {internal::kTextColour, internal::kFrameNumberColour, internal::kGridColour,
                      internal::kGroundColour, internal::kRuleColour, kLeftColour, kRightColour, kCenterColour};
  Palette p;
  auto to8 = [](double v) { return static_cast<std::uint8_t>(std::lround(std::clamp(v, 0.0, 1.0) * 255.0)); };
  p.colours.push_back({255, 255, 255});
  for (const Rgb& ink : inks) {
    for (int level = 1; level <= kLevelsPerInk; ++level) {
      const double t = static_cast<double>(level) / kLevelsPerInk;
      p.colours.push_back({to8(1.0 + t * (ink.r - 1.0)), to8(1.0 + t * (ink.g - 1.0)), to8(1.0 + t * (ink.b - 1.0))});
    }
  }
  std::vector<std::array<float, 3>> mesh_colours;
  for (const Track& track : scene.tracks) {
    if (!track.mesh) continue;
    for (const std::array<float, 3>& c : track.mesh->triangle_rgb) {
      if (mesh_colours.size() < kMeshColours && std::find(mesh_colours.begin(), mesh_colours.end(), c) == mesh_colours.end()) {
        mesh_colours.push_back(c);
      }
    }
  }
  for (const std::array<float, 3>& c : mesh_colours) {
    for (int level = 0; level < kShadesPerMeshColour; ++level) {
      const double shade = 0.3 + 0.7 * level / (kShadesPerMeshColour - 1);  // DrawMesh shades 0.35 .. 1
      p.colours.push_back({to8(c[0] * shade), to8(c[1] * shade), to8(c[2] * shade)});
    }
  }
  const int used = static_cast<int>(p.colours.size());
  while (p.colours.size() < 256) p.colours.push_back({0, 0, 0});
  p.lut.resize(32 * 32 * 32);
  for (int r = 0; r < 32; ++r) {
    for (int g = 0; g < 32; ++g) {
      for (int b = 0; b < 32; ++b) {
        const int cr = r * 255 / 31, cg = g * 255 / 31, cb = b * 255 / 31;
        int best = 0, best_d = 1 << 30;
        for (int i = 0; i < used; ++i) {
          const int dr = cr - p.colours[i][0], dg = cg - p.colours[i][1], db = cb - p.colours[i][2];
          const int d = 3 * dr * dr + 4 * dg * dg + 2 * db * db;  // rough perceptual weights
          if (d < best_d) best_d = d, best = i;
        }
        p.lut[(r << 10) | (g << 5) | b] = static_cast<std::uint8_t>(best);
      }
    }
  }
  return p;
}

int AppendToString(GifFileType* gif, const GifByteType* data, int length) {
  static_cast<std::string*>(gif->UserData)->append(reinterpret_cast<const char*>(data), length);
  return length;
}

Status GifError(const char* what, int code) {
  return Status::Error(fmt::format("render: GIF {}: {}", what, GifErrorString(code)));
}

// The screen (its palette) and the NETSCAPE2.0 extension that loops the animation forever.
Status PutLoopingScreen(GifFileType* gif, int width, int height, const Palette& palette) {
  EGifSetGifVersion(gif, true);
  std::vector<GifColorType> colours(256);
  for (int i = 0; i < 256; ++i) {
    colours[i].Red = palette.colours[i][0];
    colours[i].Green = palette.colours[i][1];
    colours[i].Blue = palette.colours[i][2];
  }
  ColorMapObject* map = GifMakeMapObject(256, colours.data());
  const int screen_ok = EGifPutScreenDesc(gif, width, height, 8, 0, map);
  GifFreeMapObject(map);
  if (screen_ok == GIF_ERROR) return GifError("screen", gif->Error);
  // Loop forever: NETSCAPE2.0 application block, sub-block {1, count lo, count hi} with count 0.
  const GifByteType netscape[] = {'N', 'E', 'T', 'S', 'C', 'A', 'P', 'E', '2', '.', '0'};
  const GifByteType loop[] = {1, 0, 0};
  if (EGifPutExtensionLeader(gif, APPLICATION_EXT_FUNC_CODE) == GIF_ERROR ||
      EGifPutExtensionBlock(gif, sizeof netscape, netscape) == GIF_ERROR ||
      EGifPutExtensionBlock(gif, sizeof loop, loop) == GIF_ERROR || EGifPutExtensionTrailer(gif) == GIF_ERROR) {
    return GifError("loop extension", gif->Error);
  }
  return Status::Ok();
}

// Where the animation's parts go: title band, a panel per track, the error line.
struct GifLayout {
  int width = 0, height = 0, panels = 0;
  double font = 0, small = 0, title_h = 0, label_h = 0, error_h = 0, panel_w = 0;
  bool has_errors = false;
};

GifLayout LayOutGif(const Scene& scene, int width, int height) {
  GifLayout l;
  l.width = width;
  l.height = height;
  l.panels = static_cast<int>(scene.tracks.size());
  l.font = std::clamp(height / 26.0, 9.0, 15.0);
  l.small = std::clamp(0.85 * l.font, 8.0, 13.0);
  l.title_h = 1.8 * l.font, l.label_h = 1.5 * l.font;
  l.has_errors = !scene.error_deg.empty();
  l.error_h = l.has_errors ? 1.6 * l.small : 0.0;
  l.panel_w = static_cast<double>(width) / l.panels;
  return l;
}

// Sheet frame `f`: title, frame number, and every panel with its caption and error line.
void DrawGifFrame(cairo_t* cr, const Scene& scene, const internal::Prepared& prepared, const GifLayout& l, size_t f,
                  double scale, DrawnGeometry* geometry) {
  internal::SetColour(cr, kBackgroundColour);
  cairo_paint(cr);
  DrawText(cr, scene.title, 6, 1.3 * l.font, l.font, 0.0, internal::kTextColour, true);
  DrawText(cr, fmt::format("frame {}", scene.frame_numbers[f]), l.width - 6, 1.3 * l.font, l.font, 1.0,
           internal::kTextColour, false);
  for (int p = 0; p < l.panels; ++p) {
    const double x0 = p * l.panel_w, x1 = x0 + l.panel_w;
    const double y0 = l.title_h + l.label_h;
    const double y1 = l.height - l.error_h - 2;  // same for every panel: one camera
    if (p > 0) internal::DrawVerticalRule(cr, x0, l.title_h, l.height);
    cairo_save(cr);
    cairo_rectangle(cr, x0, l.title_h, l.panel_w - 4, l.label_h);  // a long caption stops at its panel
    cairo_clip(cr);
    DrawText(cr, scene.tracks[p].label, x0 + 6, l.title_h + 1.1 * l.font, l.small, 0.0, internal::kTextColour, false);
    cairo_restore(cr);
    std::vector<Eigen::Vector2d> joints = internal::DrawSkeletonCell(cr, prepared, p, f, x0, y0, x1, y1, scale);
    if (p == l.panels - 1 && l.has_errors) {
      DrawText(cr, internal::ErrorText(scene.error_deg[f]), 0.5 * (x0 + x1), l.height - 0.5 * l.small, l.small, 0.5,
               internal::kTextColour, false);
    }
    if (geometry) {
      DrawnTrack& dt = geometry->tracks[p];
      dt.x0 = x0, dt.y0 = y0, dt.x1 = x1, dt.y1 = y1;
      dt.joint_px.push_back(std::move(joints));
    }
  }
}

// The drawn surface as palette indices, row by row.
void ToPaletteIndices(cairo_surface_t* surface, const Palette& palette, int width, int height,
                      std::vector<GifByteType>* indices) {
  const unsigned char* data = cairo_image_surface_get_data(surface);
  const int stride = cairo_image_surface_get_stride(surface);
  for (int y = 0; y < height; ++y) {
    const auto* px = reinterpret_cast<const std::uint32_t*>(data + static_cast<size_t>(y) * stride);
    GifByteType* out_row = indices->data() + static_cast<size_t>(y) * width;
    for (int x = 0; x < width; ++x) {
      const std::uint32_t v = px[x];  // RGB24: 0x00RRGGBB in native order
      const int r = (v >> 19) & 31, g = (v >> 11) & 31, b = (v >> 3) & 31;
      out_row[x] = palette.lut[(r << 10) | (g << 5) | b];
    }
  }
}

struct Rect {
  int x0 = 0, y0 = 0, x1 = 0, y1 = 0;  // half-open
};

// The rectangle that changed since the previous frame (one unchanged pixel when none did).
Rect ChangedRect(const std::vector<GifByteType>& indices, const std::vector<GifByteType>& previous, int width,
                 int height) {
  Rect r{width, height, 0, 0};
  for (int y = 0; y < height; ++y) {
    const size_t o = static_cast<size_t>(y) * width;
    for (int x = 0; x < width; ++x) {
      if (indices[o + x] != previous[o + x]) {
        r.x0 = std::min(r.x0, x), r.x1 = std::max(r.x1, x + 1);
        r.y0 = std::min(r.y0, y), r.y1 = std::max(r.y1, y + 1);
      }
    }
  }
  if (r.x1 <= r.x0) r = Rect{0, 0, 1, 1};
  return r;
}

// One frame: its delay, then the pixels of `rect` (frames stay in place: DISPOSE_DO_NOT).
Status PutGifFrame(GifFileType* gif, const std::vector<GifByteType>& indices, int width, const Rect& rect,
                   int delay_cs) {
  GraphicsControlBlock gcb;
  gcb.DisposalMode = DISPOSE_DO_NOT;
  gcb.UserInputFlag = false;
  gcb.DelayTime = delay_cs;
  gcb.TransparentColor = NO_TRANSPARENT_COLOR;
  GifByteType gcb_bytes[4];
  EGifGCBToExtension(&gcb, gcb_bytes);
  if (EGifPutExtension(gif, GRAPHICS_EXT_FUNC_CODE, 4, gcb_bytes) == GIF_ERROR ||
      EGifPutImageDesc(gif, rect.x0, rect.y0, rect.x1 - rect.x0, rect.y1 - rect.y0, false, nullptr) == GIF_ERROR) {
    return GifError("frame", gif->Error);
  }
  for (int y = rect.y0; y < rect.y1; ++y) {
    const GifByteType* line = indices.data() + static_cast<size_t>(y) * width + rect.x0;
    if (EGifPutLine(gif, const_cast<GifByteType*>(line), rect.x1 - rect.x0) == GIF_ERROR) {
      return GifError("pixels", gif->Error);
    }
  }
  return Status::Ok();
}

// Every sheet frame drawn, mapped onto the palette and written as only what changed.
Status PutGifFrames(GifFileType* gif, cairo_t* cr, cairo_surface_t* surface, const Scene& scene,
                    const internal::Prepared& prepared, const Palette& palette, const GifLayout& l,
                    DrawnGeometry* geometry) {
  const double scale =
      internal::FitCell(prepared, 0, l.title_h + l.label_h, l.panel_w, l.height - l.error_h - 2).scale;
  std::vector<GifByteType> indices(static_cast<size_t>(l.width) * l.height), previous(indices.size());
  double clock_s = 0.0;  // GIF delays are in 1/100 s: carry the rounding so long clips keep time
  int emitted_cs = 0;
  for (size_t f = 0; f < scene.frame_numbers.size(); ++f) {
    DrawGifFrame(cr, scene, prepared, l, f, scale, geometry);
    cairo_surface_flush(surface);
    clock_s += scene.gif_frame_time_s;
    const int due_cs = static_cast<int>(std::lround(clock_s * 100.0));
    const int delay_cs = std::clamp(due_cs - emitted_cs, 2, 65535);  // browsers slow down delays under 2
    emitted_cs += delay_cs;
    ToPaletteIndices(surface, palette, l.width, l.height, &indices);
    const Rect rect = f > 0 ? ChangedRect(indices, previous, l.width, l.height) : Rect{0, 0, l.width, l.height};
    if (Status s = PutGifFrame(gif, indices, l.width, rect, delay_cs); !s.ok()) return s;
    previous.swap(indices);
  }
  return Status::Ok();
}

}  // namespace

Status internal::DrawGifToBytes(const Scene& scene, const RenderOptions& options, std::string* gif_bytes,
                                DrawnGeometry* geometry) {
  if (Status s = ValidateScene(scene); !s.ok()) return s;
  const int panels = static_cast<int>(scene.tracks.size());
  const int width = options.width_px > 0 ? options.width_px : (panels == 2 ? 720 : 400);
  const int height = options.height_px > 0 ? options.height_px : 400;
  if (width < 64 || height < 64 || width > 4096 || height > 4096) {
    return Status::Error(fmt::format("--size: {}x{} is outside 64x64 .. 4096x4096 for a GIF", width, height));
  }
  if (!(scene.gif_frame_time_s > 0) || !std::isfinite(scene.gif_frame_time_s)) {
    return Status::Error("render: the GIF frame time must be positive");
  }
  const internal::Prepared prepared = internal::Prepare(scene, options);
  const Palette palette = BuildPalette(scene);
  std::unique_ptr<cairo_surface_t, decltype(&cairo_surface_destroy)> surface(
      cairo_image_surface_create(CAIRO_FORMAT_RGB24, width, height), cairo_surface_destroy);
  std::unique_ptr<cairo_t, decltype(&cairo_destroy)> context(cairo_create(surface.get()), cairo_destroy);
  cairo_t* cr = context.get();
  {
    // Grey anti-aliasing only: sub-pixel colour fringes would fall between palette ramps.
    cairo_font_options_t* fo = cairo_font_options_create();
    cairo_font_options_set_antialias(fo, CAIRO_ANTIALIAS_GRAY);
    cairo_set_font_options(cr, fo);
    cairo_font_options_destroy(fo);
  }
  if (geometry) {
    geometry->width_px = width;
    geometry->height_px = height;
    geometry->tracks.assign(panels, DrawnTrack());
  }
  gif_bytes->clear();
  int error = 0;
  GifFileType* gif = EGifOpen(gif_bytes, AppendToString, &error);
  if (!gif) return GifError("open", error);
  Status status = PutLoopingScreen(gif, width, height, palette);
  if (status.ok()) status = PutGifFrames(gif, cr, surface.get(), scene, prepared, palette,
                                         LayOutGif(scene, width, height), geometry);
  // EGifCloseFile frees `gif` even when it fails.
  int close_error = 0;
  if (EGifCloseFile(gif, &close_error) == GIF_ERROR && status.ok()) status = GifError("close", close_error);
  return status;
}

}  // namespace bvhfit::render
