// Shared between the PNG and GIF drawers of libbvhfit_draw.so (tools/render/draw/); not a
// public header, and nothing outside the module includes it (it includes Cairo).
#pragma once

#include <cairo.h>

#include <string>
#include <vector>

#include <Eigen/Core>

#include "tools/render/render.h"

namespace bvhfit::render::internal {

// Fixed inks besides the side colours (the GIF palette is built from all of them).
constexpr Rgb kTextColour{0.08, 0.08, 0.10};
constexpr Rgb kFrameNumberColour{0.40, 0.40, 0.44};
constexpr Rgb kGridColour{0.86, 0.86, 0.86};
constexpr Rgb kGroundColour{0.62, 0.62, 0.62};
constexpr Rgb kRuleColour{0.78, 0.78, 0.80};

struct Bone {
  int from = 0, to = 0;  // point indices (joints, then End Sites)
  Side side = Side::kCenter;
};

// One track's drawing-axes points per frame, after the root follow.
struct PreparedTrack {
  std::vector<std::vector<Vec3>> points;  // [frame][point]
  std::vector<Vec3> shift;                // horizontal root shift subtracted, per frame
  std::vector<Bone> bones;
  std::vector<int> dots;                  // drawn joints
  std::vector<std::vector<int>> planted;  // [frame]: joints marked as planted (Track::planted)
  std::vector<Side> sides;
  double height = 1.0;                    // extent along up over the clip, drawing units
  double ground = 0.0;                    // up coordinate of the ground plane
  int root = 0;
  int num_joints = 0;
  const SkinnedMesh* mesh = nullptr;       // drawn instead of bones when set
  std::vector<std::vector<Vec3>> mesh_points;  // [frame][vertex], drawing axes, shifted
};

// Orthographic camera: screen x = right . p, screen y = up . p (y up), depth = toward . p.
struct Camera {
  Vec3 right = Vec3::UnitX(), up = Vec3::UnitY(), toward = Vec3::UnitZ();
  Eigen::Vector2d Screen(const Vec3& p) const { return Eigen::Vector2d(right.dot(p), up.dot(p)); }
};

struct Prepared {
  std::vector<PreparedTrack> tracks;
  Camera camera;
  Vec3 up, left, forward;                 // the character's axes in drawing axes
  Eigen::Vector2d screen_lo, screen_hi;   // union bounding box, screen units
  double grid_spacing = 1.0;              // drawing units
};

// Maps screen units into one cell, the same scale for every cell of a picture.
struct CellFit {
  double scale = 1.0;
  Eigen::Vector2d screen_mid, px_mid;
  Eigen::Vector2d Pixel(const Eigen::Vector2d& s) const {
    return Eigen::Vector2d(px_mid.x() + scale * (s.x() - screen_mid.x()), px_mid.y() - scale * (s.y() - screen_mid.y()));
  }
};

Prepared Prepare(const Scene& scene, const RenderOptions& options);
double NiceStep(double approx);  // 1, 2 or 5 times a power of ten near approx
// `scale` > 0 forces the px per screen unit (the smallest cell's, so every cell agrees).
CellFit FitCell(const Prepared& prepared, double x0, double y0, double x1, double y1, double scale = 0.0);
void SetColour(cairo_t* cr, const Rgb& c);
Rgb SideColour(Side side);
// A 1 px rule between cells or rows, on the pixel grid (the fixed coordinate floored, plus
// half a pixel, so it stays sharp).
void DrawVerticalRule(cairo_t* cr, double x, double y0, double y1);
void DrawHorizontalRule(cairo_t* cr, double y, double x0, double x1);
// align_x: 0 left, 0.5 centre, 1 right of x. y is the baseline.
void DrawText(cairo_t* cr, const std::string& text, double x, double y, double size, double align_x,
              const Rgb& colour, bool bold);
double TextWidth(cairo_t* cr, const std::string& text, double size, bool bold);
// Grid, bones, joints of one track at one frame inside the rectangle; returns every joint's pixel.
std::vector<Eigen::Vector2d> DrawSkeletonCell(cairo_t* cr, const Prepared& prepared, int track, size_t frame,
                                              double x0, double y0, double x1, double y1, double scale);
void DrawLegend(cairo_t* cr, double x_right, double baseline, double font, double grid_spacing);
std::string ErrorText(double error_deg);

// What render.h's RenderPngToBytes and RenderGifToBytes do, with Cairo linked in.
Status DrawPngToBytes(const Scene& scene, const RenderOptions& options, std::string* png_bytes,
                      DrawnGeometry* geometry);
Status DrawGifToBytes(const Scene& scene, const RenderOptions& options, std::string* gif_bytes,
                      DrawnGeometry* geometry);

}  // namespace bvhfit::render::internal
