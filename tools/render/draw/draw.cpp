// Drawing: the camera, the contact sheet and the GIF panels, rasterised with Cairo. Part of
// libbvhfit_draw.so (src/module.h); tools/render/render.cpp calls it through DrawModule.
#include "tools/render/draw/draw_internal.h"

#include <cairo.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <string>
#include <utility>

#include <fmt/format.h>

#include "tools/render/mesh.h"

namespace bvhfit::render {
namespace {

Vec3 UpVector(UpAxis up) { return up == UpAxis::kY ? Vec3::UnitY() : Vec3::UnitZ(); }

}  // namespace

namespace internal {

namespace {

// A track's drawn joints (dots), its bones (to drawn parents, then to End Sites) and the
// End Sites as points after the joints; the followed root.
void TrackBones(const Track& track, PreparedTrack* pt, std::vector<std::pair<int, Vec3>>* end_sites) {
  const Skeleton& sk = track.skeleton;
  const int n = sk.size();
  auto drawn = [&](int j) { return track.drawn.empty() || track.drawn[j]; };
  int root = -1;
  for (int j = 0; j < n; ++j) {
    if (!drawn(j)) continue;
    if (root < 0) root = j;
    pt->dots.push_back(j);
    const int p = sk.parents[j];
    if (p != kNoParent && drawn(p)) pt->bones.push_back(Bone{p, j, pt->sides[j]});
  }
  for (int j = 0; j < n && j < static_cast<int>(sk.end_sites.size()); ++j) {
    if (!drawn(j)) continue;
    for (const Vec3& e : sk.end_sites[j]) {
      pt->bones.push_back(Bone{j, n + static_cast<int>(end_sites->size()), pt->sides[j]});
      end_sites->emplace_back(j, e);
    }
  }
  if (root < 0) root = 0;
  if (track.follow_joint >= 0 && track.follow_joint < n) root = track.follow_joint;
  pt->root = root;
  pt->num_joints = n;
}

// Extent along `up` of the drawn points seen so far.
struct UpRange {
  double lo = std::numeric_limits<double>::infinity(), hi = -std::numeric_limits<double>::infinity();
  void Add(double v) { lo = std::min(lo, v), hi = std::max(hi, v); }
};

// Per frame: the points in drawing axes with the followed root's horizontal position taken
// off (kept as the shift), and the drawn points' extent along up.
void TrackFramePoints(const Track& track, const std::vector<std::pair<int, Vec3>>& end_sites, const Vec3& up,
                      bool follow_root, PreparedTrack* pt, UpRange* range) {
  const int n = track.skeleton.size();
  const Mat3 m = track.scale * track.drawing_from_track_axes;
  auto drawn = [&](int j) { return track.drawn.empty() || track.drawn[j]; };
  for (const std::vector<Transform>& world : track.world_from_joint) {
    std::vector<Vec3> pts(n + end_sites.size());
    for (int j = 0; j < n; ++j) pts[j] = m * world[j].translation;
    for (size_t e = 0; e < end_sites.size(); ++e) {
      pts[n + e] = m * world[end_sites[e].first].Apply(end_sites[e].second);
    }
    Vec3 shift = Vec3::Zero();
    if (follow_root) shift = pts[pt->root] - up * up.dot(pts[pt->root]);
    for (Vec3& p : pts) p -= shift;
    for (int j = 0; j < n; ++j) {
      if (drawn(j)) range->Add(up.dot(pts[j]));
    }
    for (size_t e = 0; e < end_sites.size(); ++e) range->Add(up.dot(pts[n + e]));
    pt->points.push_back(std::move(pts));
    pt->shift.push_back(shift);
  }
}

// A meshed track's skinned vertices per frame (drawing axes, shifted as the points) and its
// rest floor along up (infinity without a mesh).
double TrackMeshPoints(const Track& track, const Vec3& up, PreparedTrack* pt, UpRange* range) {
  if (!track.mesh) return std::numeric_limits<double>::infinity();
  const Mat3 m = track.scale * track.drawing_from_track_axes;
  pt->mesh = track.mesh.get();
  std::vector<Vec3> skinned;
  for (size_t f = 0; f < track.world_from_joint.size(); ++f) {
    SkinVertices(*track.mesh, track.world_from_joint[f], &skinned);
    for (Vec3& v : skinned) {
      v = m * v - pt->shift[f];
      range->Add(up.dot(v));
    }
    pt->mesh_points.push_back(skinned);
  }
  // drawing_from_track_axes turns the track's up onto `up`, so a height scales by `scale`.
  if (std::isfinite(track.floor_height)) return track.scale * track.floor_height;
  double rest_floor = std::numeric_limits<double>::infinity();
  for (const Vec3& v : track.mesh->rest_positions) rest_floor = std::min(rest_floor, up.dot(m * v));
  return rest_floor;
}

PreparedTrack PrepareTrack(const Track& track, UpAxis up_axis, bool follow_root) {
  const Vec3 up = UpVector(up_axis);
  PreparedTrack pt;
  pt.planted = track.planted;
  pt.sides = track.sides.empty() ? ClassifySides(track.skeleton, up_axis) : track.sides;
  std::vector<std::pair<int, Vec3>> end_sites;  // joint, local offset
  TrackBones(track, &pt, &end_sites);
  UpRange range;
  TrackFramePoints(track, end_sites, up, follow_root, &pt, &range);
  const double rest_floor = TrackMeshPoints(track, up, &pt, &range);
  pt.height = std::max(range.hi - range.lo, 1e-9);
  // The ground: the drawing axes' zero when the feet are near it (so floating or sinking
  // shows), else the lowest point of the clip. A mesh stands on its rest floor, so feet
  // that sink below it show as sinking.
  pt.ground = std::abs(range.lo) <= 0.25 * pt.height ? 0.0 : range.lo;
  if (std::isfinite(rest_floor)) pt.ground = rest_floor;
  return pt;
}

// Lateral axis from the target's first drawn pose (its left minus its right), so "front"
// looks at the character's face at the start of the clip whatever way the rig faces.
Vec3 LateralAxis(const PreparedTrack& pt, UpAxis up_axis) {
  const Vec3 up = UpVector(up_axis);
  Vec3 left = up_axis == UpAxis::kY ? Vec3(Vec3::UnitX()) : Vec3(-Vec3::UnitX());
  Vec3 sum_left = Vec3::Zero(), sum_right = Vec3::Zero();
  int num_left = 0, num_right = 0;
  for (int j : pt.dots) {
    const Vec3& p = pt.points[0][j];
    if (pt.sides[j] == Side::kLeft) sum_left += p, ++num_left;
    if (pt.sides[j] == Side::kRight) sum_right += p, ++num_right;
  }
  if (num_left > 0 && num_right > 0) {
    Vec3 d = sum_left / num_left - sum_right / num_right;
    d -= up * up.dot(d);
    if (d.norm() > 1e-9) left = d.normalized();
  }
  return left;
}

// The orthographic camera of `view` for a character with these axes.
Camera ViewCamera(View view, const Vec3& up, const Vec3& left, const Vec3& forward) {
  Vec3 toward = forward, hint = up;
  switch (view) {
    case View::kFront: break;
    case View::kSide: toward = left; break;
    case View::kTop: toward = up, hint = -forward; break;
    case View::kThreeQuarter: {
      const double elevation = DegToRad(20.0);
      toward = (std::cos(elevation) * (forward + left).normalized() + std::sin(elevation) * up).normalized();
      break;
    }
  }
  Camera camera;
  camera.right = hint.cross(toward).normalized();
  camera.up = toward.cross(camera.right);
  camera.toward = toward;
  return camera;
}

// Union bounding box in screen units over every track and frame, with each track's ground
// under its root so the ground line is in view.
void ScreenBounds(const Scene& scene, Prepared* out) {
  Eigen::Vector2d lo(std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity());
  Eigen::Vector2d hi = -lo;
  auto grow = [&](const Vec3& p) {
    const Eigen::Vector2d s = out->camera.Screen(p);
    lo = lo.cwiseMin(s);
    hi = hi.cwiseMax(s);
  };
  for (size_t t = 0; t < out->tracks.size(); ++t) {
    const PreparedTrack& pt = out->tracks[t];
    for (const std::vector<Vec3>& pts : pt.mesh_points) {
      for (const Vec3& v : pts) grow(v);
    }
    for (const std::vector<Vec3>& pts : pt.points) {
      for (int j : pt.dots) grow(pts[j]);
      for (size_t k = scene.tracks[t].skeleton.size(); k < pts.size(); ++k) grow(pts[k]);
      const Vec3 r = pts[pt.root];
      grow(r - out->up * (out->up.dot(r) - pt.ground));
    }
  }
  out->screen_lo = lo;
  out->screen_hi = hi;
}

}  // namespace

Prepared Prepare(const Scene& scene, const RenderOptions& options) {
  Prepared out;
  for (const Track& track : scene.tracks) out.tracks.push_back(PrepareTrack(track, scene.up, options.follow_root));
  out.up = UpVector(scene.up);
  out.left = LateralAxis(out.tracks.back(), scene.up);
  out.forward = out.left.cross(out.up);
  out.camera = ViewCamera(options.view, out.up, out.left, out.forward);
  ScreenBounds(scene, &out);
  double max_height = 0.0;
  for (const PreparedTrack& pt : out.tracks) max_height = std::max(max_height, pt.height);
  out.grid_spacing = NiceStep(max_height / 3.0);
  return out;
}

double NiceStep(double approx) {
  if (!(approx > 0) || !std::isfinite(approx)) return 1.0;
  const double p = std::pow(10.0, std::floor(std::log10(approx)));
  const double m = approx / p;
  return (m < 1.5 ? 1.0 : m < 3.5 ? 2.0 : m < 7.5 ? 5.0 : 10.0) * p;
}

CellFit FitCell(const Prepared& prepared, double x0, double y0, double x1, double y1, double scale) {
  CellFit fit;
  const double pad = std::max(3.0, 0.04 * std::min(x1 - x0, y1 - y0));
  const Eigen::Vector2d size = (prepared.screen_hi - prepared.screen_lo).cwiseMax(1e-9);
  fit.scale = std::min((x1 - x0 - 2 * pad) / size.x(), (y1 - y0 - 2 * pad) / size.y());
  fit.scale = scale > 0 ? scale : std::max(fit.scale, 1e-12);
  fit.screen_mid = 0.5 * (prepared.screen_lo + prepared.screen_hi);
  fit.px_mid = Eigen::Vector2d(0.5 * (x0 + x1), 0.5 * (y0 + y1));
  return fit;
}

void SetColour(cairo_t* cr, const Rgb& c) { cairo_set_source_rgb(cr, c.r, c.g, c.b); }

Rgb SideColour(Side side) {
  switch (side) {
    case Side::kLeft: return kLeftColour;
    case Side::kRight: return kRightColour;
    case Side::kCenter: return kCenterColour;
  }
  return kCenterColour;
}

void DrawVerticalRule(cairo_t* cr, double x, double y0, double y1) {
  SetColour(cr, kRuleColour);
  cairo_set_line_width(cr, 1.0);
  cairo_move_to(cr, std::floor(x) + 0.5, y0);
  cairo_line_to(cr, std::floor(x) + 0.5, y1);
  cairo_stroke(cr);
}

void DrawHorizontalRule(cairo_t* cr, double y, double x0, double x1) {
  SetColour(cr, kRuleColour);
  cairo_set_line_width(cr, 1.0);
  cairo_move_to(cr, x0, std::floor(y) + 0.5);
  cairo_line_to(cr, x1, std::floor(y) + 0.5);
  cairo_stroke(cr);
}

void DrawText(cairo_t* cr, const std::string& text, double x, double y, double size, double align_x,
              const Rgb& colour, bool bold) {
  cairo_select_font_face(cr, "DejaVu Sans", CAIRO_FONT_SLANT_NORMAL,
                         bold ? CAIRO_FONT_WEIGHT_BOLD : CAIRO_FONT_WEIGHT_NORMAL);
  cairo_set_font_size(cr, size);
  cairo_text_extents_t ext;
  cairo_text_extents(cr, text.c_str(), &ext);
  SetColour(cr, colour);
  cairo_move_to(cr, x - align_x * ext.x_advance, y);
  cairo_show_text(cr, text.c_str());
}

double TextWidth(cairo_t* cr, const std::string& text, double size, bool bold) {
  cairo_select_font_face(cr, "DejaVu Sans", CAIRO_FONT_SLANT_NORMAL,
                         bold ? CAIRO_FONT_WEIGHT_BOLD : CAIRO_FONT_WEIGHT_NORMAL);
  cairo_set_font_size(cr, size);
  cairo_text_extents_t ext;
  cairo_text_extents(cr, text.c_str(), &ext);
  return ext.x_advance;
}

// Flat-shaded triangles, back faces culled, far to near (painter's order). One light from
// over the camera's shoulder; no antialiasing, so shared edges leave no seams.
template <typename ToPixel>
void DrawMesh(cairo_t* cr, const Prepared& prepared, const SkinnedMesh& mesh, const std::vector<Vec3>& points,
              const ToPixel& px) {
  const Vec3 light = (prepared.camera.toward + 0.6 * prepared.up + 0.3 * prepared.camera.right).normalized();
  struct Face {
    double depth;
    int triangle;
    double shade;
  };
  std::vector<Face> faces;
  faces.reserve(mesh.triangles.size());
  for (size_t t = 0; t < mesh.triangles.size(); ++t) {
    const std::array<int, 3>& tri = mesh.triangles[t];
    const Vec3& a = points[tri[0]];
    const Vec3 normal = (points[tri[1]] - a).cross(points[tri[2]] - a);
    const double facing = normal.dot(prepared.camera.toward);
    if (!(facing > 0)) continue;  // back face, or seen edge-on
    const double n = normal.norm();
    const double depth = prepared.camera.toward.dot(a + points[tri[1]] + points[tri[2]]);
    faces.push_back(Face{depth, static_cast<int>(t), 0.35 + 0.65 * std::max(0.0, normal.dot(light) / n)});
  }
  std::sort(faces.begin(), faces.end(), [](const Face& x, const Face& y) { return x.depth < y.depth; });
  const cairo_antialias_t antialias = cairo_get_antialias(cr);
  cairo_set_antialias(cr, CAIRO_ANTIALIAS_NONE);
  for (const Face& face : faces) {
    const std::array<int, 3>& tri = mesh.triangles[face.triangle];
    const std::array<float, 3>& rgb = mesh.triangle_rgb[face.triangle];
    cairo_set_source_rgb(cr, std::min(1.0, rgb[0] * face.shade), std::min(1.0, rgb[1] * face.shade),
                         std::min(1.0, rgb[2] * face.shade));
    const Eigen::Vector2d a = px(points[tri[0]]), b = px(points[tri[1]]), c = px(points[tri[2]]);
    cairo_move_to(cr, a.x(), a.y());
    cairo_line_to(cr, b.x(), b.y());
    cairo_line_to(cr, c.x(), c.y());
    cairo_close_path(cr);
    cairo_fill(cr);
  }
  cairo_set_antialias(cr, antialias);
}

namespace {

// The ground grid, fixed in the world: it moves by the followed root's shift. Seen edge-on
// (front, side) it is a darker line under the feet.
template <typename ToPixel>
void DrawGroundGrid(cairo_t* cr, const Prepared& prepared, const PreparedTrack& pt, size_t frame, double line_px,
                    const ToPixel& px) {
  const Vec3& shift = pt.shift[frame];
  const double s = prepared.grid_spacing;
  double lmin = 1e300, lmax = -1e300, fmin = 1e300, fmax = -1e300;
  for (const std::vector<Vec3>& frame_pts : pt.points) {
    for (int j : pt.dots) {
      lmin = std::min(lmin, frame_pts[j].dot(prepared.left));
      lmax = std::max(lmax, frame_pts[j].dot(prepared.left));
      fmin = std::min(fmin, frame_pts[j].dot(prepared.forward));
      fmax = std::max(fmax, frame_pts[j].dot(prepared.forward));
    }
  }
  const double margin = std::max(0.5 * pt.height, s);
  lmin -= margin, lmax += margin, fmin -= margin, fmax += margin;
  const Vec3 ground = prepared.up * pt.ground;
  const double shift_l = shift.dot(prepared.left), shift_f = shift.dot(prepared.forward);
  cairo_set_line_width(cr, line_px);
  SetColour(cr, kGridColour);
  auto grid_line = [&](const Vec3& a, const Vec3& b) {
    const Eigen::Vector2d pa = px(a), pb = px(b);
    if ((pa - pb).norm() < 0.5) return;  // seen edge-on
    cairo_move_to(cr, pa.x(), pa.y());
    cairo_line_to(cr, pb.x(), pb.y());
  };
  const int max_lines = 200;
  int lines = 0;
  for (double k = std::ceil((lmin + shift_l) / s); k * s - shift_l <= lmax && lines < max_lines; ++k, ++lines) {
    const double l = k * s - shift_l;
    grid_line(ground + l * prepared.left + fmin * prepared.forward, ground + l * prepared.left + fmax * prepared.forward);
  }
  lines = 0;
  for (double k = std::ceil((fmin + shift_f) / s); k * s - shift_f <= fmax && lines < max_lines; ++k, ++lines) {
    const double f = k * s - shift_f;
    grid_line(ground + lmin * prepared.left + f * prepared.forward, ground + lmax * prepared.left + f * prepared.forward);
  }
  cairo_stroke(cr);
  if (std::abs(prepared.camera.toward.dot(prepared.up)) < 1e-6) {
    SetColour(cr, kGroundColour);
    cairo_set_line_width(cr, 1.5 * line_px);
    grid_line(ground + lmin * prepared.left + (0.5 * (fmin + fmax)) * prepared.forward,
              ground + lmax * prepared.left + (0.5 * (fmin + fmax)) * prepared.forward);
    cairo_stroke(cr);
  }
}

// Sticks: bones far to near (so the near limb is on top), a dot per drawn joint, and a
// green dot on the ground under each planted foot.
template <typename ToPixel>
void DrawSticks(cairo_t* cr, const Prepared& prepared, const PreparedTrack& pt, size_t frame, double bone_px,
                const ToPixel& px) {
  const std::vector<Vec3>& pts = pt.points[frame];
  std::vector<std::pair<double, int>> order;
  for (size_t b = 0; b < pt.bones.size(); ++b) {
    const double depth = prepared.camera.toward.dot(pts[pt.bones[b].from] + pts[pt.bones[b].to]);
    order.emplace_back(depth, static_cast<int>(b));
  }
  std::sort(order.begin(), order.end());
  cairo_set_line_width(cr, bone_px);
  for (const auto& [depth, b] : order) {
    const Bone& bone = pt.bones[b];
    const Eigen::Vector2d a = px(pts[bone.from]), c = px(pts[bone.to]);
    SetColour(cr, SideColour(bone.side));
    cairo_move_to(cr, a.x(), a.y());
    cairo_line_to(cr, c.x(), c.y());
    cairo_stroke(cr);
  }
  for (int j : pt.dots) {
    const Eigen::Vector2d a = px(pts[j]);
    SetColour(cr, SideColour(pt.sides[j]));
    cairo_arc(cr, a.x(), a.y(), 1.25 * bone_px, 0, 2 * kPi);
    cairo_fill(cr);
  }
  if (frame < pt.planted.size()) {
    SetColour(cr, kPlantedColour);
    for (int j : pt.planted[frame]) {
      const Vec3 on_ground = pts[j] + (pt.ground - pts[j].dot(prepared.up)) * prepared.up;
      const Eigen::Vector2d a = px(on_ground);
      cairo_arc(cr, a.x(), a.y(), 2.2 * bone_px, 0, 2 * kPi);
      cairo_fill(cr);
    }
  }
}

}  // namespace

std::vector<Eigen::Vector2d> DrawSkeletonCell(cairo_t* cr, const Prepared& prepared, int track, size_t frame,
                                              double x0, double y0, double x1, double y1, double scale) {
  const PreparedTrack& pt = prepared.tracks[track];
  const CellFit fit = FitCell(prepared, x0, y0, x1, y1, scale);
  auto px = [&](const Vec3& p) { return fit.Pixel(prepared.camera.Screen(p)); };
  cairo_save(cr);
  cairo_rectangle(cr, x0, y0, x1 - x0, y1 - y0);
  cairo_clip(cr);
  cairo_set_line_cap(cr, CAIRO_LINE_CAP_ROUND);
  const double cell = std::min(x1 - x0, y1 - y0);
  DrawGroundGrid(cr, prepared, pt, frame, std::max(1.0, cell / 300.0), px);
  if (pt.mesh) {
    DrawMesh(cr, prepared, *pt.mesh, pt.mesh_points[frame], px);
  } else {
    DrawSticks(cr, prepared, pt, frame, std::clamp(cell / 90.0, 1.6, 4.0), px);
  }
  cairo_restore(cr);
  std::vector<Eigen::Vector2d> joints;
  for (int j = 0; j < pt.num_joints; ++j) joints.push_back(px(pt.points[frame][j]));
  return joints;
}

void DrawLegend(cairo_t* cr, double x_right, double baseline, double font, double grid_spacing) {
  struct Item {
    std::string text;
    Rgb colour;
  };
  const Item items[] = {{"left", kLeftColour}, {"right", kRightColour}, {"centre", kCenterColour}};
  const std::string grid = fmt::format("grid {:g} units", grid_spacing);
  const double swatch = 0.8 * font, gap = 0.35 * font, space = 1.1 * font;
  double total = TextWidth(cr, grid, font, false);
  for (const Item& item : items) total += swatch + gap + TextWidth(cr, item.text, font, false) + space;
  double x = x_right - total;
  for (const Item& item : items) {
    SetColour(cr, item.colour);
    cairo_rectangle(cr, x, baseline - swatch, swatch, swatch);
    cairo_fill(cr);
    x += swatch + gap;
    DrawText(cr, item.text, x, baseline, font, 0.0, kTextColour, false);
    x += TextWidth(cr, item.text, font, false) + space;
  }
  DrawText(cr, grid, x, baseline, font, 0.0, kFrameNumberColour, false);
}

std::string ErrorText(double error_deg) {
  if (!std::isfinite(error_deg)) return "err not measured";
  return fmt::format("err {:.1f}\u00b0", error_deg);
}

}  // namespace internal

namespace {

using internal::DrawText;

cairo_status_t AppendToString(void* closure, const unsigned char* data, unsigned int length) {
  static_cast<std::string*>(closure)->append(reinterpret_cast<const char*>(data), length);
  return CAIRO_STATUS_SUCCESS;
}

struct SurfaceDeleter {
  void operator()(cairo_surface_t* s) const { cairo_surface_destroy(s); }
};
struct ContextDeleter {
  void operator()(cairo_t* c) const { cairo_destroy(c); }
};

}  // namespace

namespace {

// Where the contact sheet's parts go: the title band, a row per track, a cell per frame.
struct SheetLayout {
  int width = 0, height = 0, rows = 0;
  double pad = 6.0, cell_w = 0, font = 0, small = 0, title_h = 0, row_h = 0, label_h = 0, error_h = 0;
};

// One row: caption, separator, and a cell per frame (frame number; error line under the
// last row).
void DrawSheetRow(cairo_t* cr, const Scene& scene, const internal::Prepared& prepared, const SheetLayout& l, int r,
                  double scale, DrawnGeometry* geometry) {
  const double ry0 = l.title_h + r * l.row_h, ry1 = ry0 + l.row_h;
  internal::DrawHorizontalRule(cr, ry0, l.pad, l.width - l.pad);
  DrawText(cr, scene.tracks[r].label, l.pad, ry0 + 1.15 * l.font, l.font, 0.0, internal::kTextColour, false);
  // The error band is in every row, so cells match and the camera is shared.
  const double cy0 = ry0 + l.label_h, cy1 = ry1 - l.error_h;
  if (geometry) {
    DrawnTrack& dt = geometry->tracks[r];
    dt.x0 = l.pad, dt.y0 = cy0, dt.x1 = l.width - l.pad, dt.y1 = cy1;
  }
  for (size_t f = 0; f < scene.frame_numbers.size(); ++f) {
    const double cx0 = l.pad + f * l.cell_w, cx1 = cx0 + l.cell_w;
    if (f > 0) internal::DrawVerticalRule(cr, cx0, cy0, ry1);
    std::vector<Eigen::Vector2d> joints =
        internal::DrawSkeletonCell(cr, prepared, r, f, cx0, cy0 + 1.2 * l.small, cx1, cy1, scale);
    DrawText(cr, fmt::format("f {}", scene.frame_numbers[f]), cx0 + 4, cy0 + l.small, l.small, 0.0,
             internal::kFrameNumberColour, false);
    if (l.error_h > 0 && r == l.rows - 1) {
      DrawText(cr, internal::ErrorText(scene.error_deg[f]), 0.5 * (cx0 + cx1), ry1 - 0.45 * l.small, l.small, 0.5,
               internal::kTextColour, false);
    }
    if (geometry) geometry->tracks[r].joint_px.push_back(std::move(joints));
  }
}

Status EncodePng(cairo_surface_t* surface, std::string* png_bytes) {
  cairo_surface_flush(surface);
  if (cairo_surface_status(surface) != CAIRO_STATUS_SUCCESS) {
    return Status::Error(fmt::format("render: cairo: {}", cairo_status_to_string(cairo_surface_status(surface))));
  }
  png_bytes->clear();
  const cairo_status_t st = cairo_surface_write_to_png_stream(surface, AppendToString, png_bytes);
  if (st != CAIRO_STATUS_SUCCESS) return Status::Error(fmt::format("render: PNG: {}", cairo_status_to_string(st)));
  return Status::Ok();
}

}  // namespace

Status internal::DrawPngToBytes(const Scene& scene, const RenderOptions& options, std::string* png_bytes,
                                DrawnGeometry* geometry) {
  if (Status s = ValidateScene(scene); !s.ok()) return s;
  const size_t frames = scene.frame_numbers.size();
  SheetLayout l;
  l.rows = static_cast<int>(scene.tracks.size());
  l.width = options.width_px > 0 ? options.width_px : 1400;
  l.height = options.height_px > 0 ? options.height_px : (l.rows == 2 ? 560 : 320);
  if (l.width < 64 || l.height < 64 || l.width > 16384 || l.height > 16384) {
    return Status::Error(fmt::format("--size: {}x{} is outside 64x64 .. 16384x16384", l.width, l.height));
  }
  l.cell_w = (l.width - 2 * l.pad) / static_cast<double>(frames);
  if (l.cell_w < 24.0) {
    return Status::Error(fmt::format("--frames: {} frames do not fit across {} px (at most {}); use a larger STEP",
                                     frames, l.width, static_cast<int>((l.width - 2 * l.pad) / 24.0)));
  }
  l.font = std::clamp(l.height / 34.0, 9.0, 16.0);
  l.small = std::clamp(0.85 * l.font, 8.0, 14.0);
  l.title_h = 1.9 * l.font;
  l.row_h = (l.height - l.title_h - l.pad) / l.rows;
  l.label_h = 1.5 * l.font;
  l.error_h = scene.error_deg.empty() ? 0.0 : 1.5 * l.small;
  const internal::Prepared prepared = internal::Prepare(scene, options);
  std::unique_ptr<cairo_surface_t, SurfaceDeleter> surface(
      cairo_image_surface_create(CAIRO_FORMAT_RGB24, l.width, l.height));
  std::unique_ptr<cairo_t, ContextDeleter> context(cairo_create(surface.get()));
  cairo_t* cr = context.get();
  internal::SetColour(cr, kBackgroundColour);
  cairo_paint(cr);
  DrawText(cr, scene.title, l.pad, 1.35 * l.font, l.font, 0.0, internal::kTextColour, true);
  internal::DrawLegend(cr, l.width - l.pad, 1.35 * l.font, l.small, prepared.grid_spacing);
  // The smallest cell (the target's, above its error line) sets the scale for every cell.
  const double scale =
      internal::FitCell(prepared, 0, 0, l.cell_w, l.row_h - l.label_h - 1.2 * l.small - l.error_h).scale;
  if (geometry) {
    geometry->width_px = l.width;
    geometry->height_px = l.height;
    geometry->tracks.assign(l.rows, DrawnTrack());
  }
  for (int r = 0; r < l.rows; ++r) DrawSheetRow(cr, scene, prepared, l, r, scale, geometry);
  return EncodePng(surface.get(), png_bytes);
}

}  // namespace bvhfit::render
