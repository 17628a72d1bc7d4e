// What a picture is made of, without drawing it: sides, views, scene checks, and the
// call into libbvhfit_draw.so (src/module.h), which rasterises with Cairo and giflib
// (tools/render/draw/), so only a command that draws loads them.
#include "tools/render/render.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <string>

#include <fmt/format.h>

#include "src/io.h"
#include "src/module.h"
#include "tools/render/draw_module.h"

namespace bvhfit::render {
namespace {

Vec3 UpVector(UpAxis up) { return up == UpAxis::kY ? Vec3::UnitY() : Vec3::UnitZ(); }

// Splits a joint name into lower-case words at separators, case changes and digits:
// "LHipJoint" -> l hip joint, "UpperArmR" -> upper arm r, "mixamorig:LeftArm" -> mixamorig left arm.
std::vector<std::string> NameWords(const std::string& name) {
  std::vector<std::string> words;
  std::string current;
  auto flush = [&] {
    if (!current.empty()) words.push_back(current);
    current.clear();
  };
  const size_t n = name.size();
  for (size_t i = 0; i < n; ++i) {
    const unsigned char c = static_cast<unsigned char>(name[i]);
    if (!std::isalnum(c)) {
      flush();
      continue;
    }
    if (!current.empty()) {
      const unsigned char prev = static_cast<unsigned char>(name[i - 1]);
      const bool next_lower = i + 1 < n && std::islower(static_cast<unsigned char>(name[i + 1]));
      if (std::isdigit(c) != std::isdigit(prev)) {
        flush();
      } else if (std::isupper(c) && std::islower(prev)) {
        flush();  // camelCase boundary
      } else if (std::isupper(c) && std::isupper(prev) && next_lower) {
        flush();  // "LHip": the last capital of a run starts the next word
      }
    }
    current.push_back(static_cast<char>(std::tolower(c)));
  }
  flush();
  return words;
}

}  // namespace

Side SideFromName(const std::string& name) {
  for (const std::string& w : NameWords(name)) {
    if (w == "left" || w == "l" || w == "lft") return Side::kLeft;
    if (w == "right" || w == "r" || w == "rt" || w == "rgt") return Side::kRight;
  }
  return Side::kCenter;
}

std::vector<Side> ClassifySides(const Skeleton& skeleton, UpAxis up) {
  const int n = skeleton.size();
  std::vector<Side> sides(n, Side::kCenter);
  bool any_named = false;
  for (int i = 0; i < n; ++i) {
    sides[i] = SideFromName(skeleton.names[i]);
    if (sides[i] != Side::kCenter) {
      any_named = true;
    } else if (skeleton.parents[i] != kNoParent) {
      sides[i] = sides[skeleton.parents[i]];  // fingers, toes, unnamed helpers
    }
  }
  if (any_named || n == 0) return sides;

  // No names to go by: the rest pose is widest across the shoulders (T or A pose), so the
  // wider horizontal axis is lateral. Joints near the middle stay centre.
  const std::vector<Vec3> rest = RestWorldPositions(skeleton);
  const Vec3 up_axis = UpVector(up);
  Vec3 lo = rest[0], hi = rest[0];
  for (const Vec3& p : rest) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  const Vec3 extent = hi - lo;
  const double height = extent.dot(up_axis);
  Vec3 lateral = Vec3::UnitX();
  if (up == UpAxis::kY && extent.z() > extent.x()) lateral = Vec3::UnitZ();
  if (up == UpAxis::kZ) lateral = extent.y() > extent.x() ? Vec3(Vec3::UnitY()) : Vec3(-Vec3::UnitX());
  const double middle = rest[0].dot(lateral);
  const double threshold = 0.03 * std::max(height, extent.maxCoeff());
  for (int i = 0; i < n; ++i) {
    const double d = rest[i].dot(lateral) - middle;
    sides[i] = d > threshold ? Side::kLeft : d < -threshold ? Side::kRight : Side::kCenter;
  }
  return sides;
}

Status ParseView(const std::string& text, View* out) {
  if (text == "front") *out = View::kFront;
  else if (text == "side") *out = View::kSide;
  else if (text == "top") *out = View::kTop;
  else if (text == "three-quarter") *out = View::kThreeQuarter;
  else return Status::Error(fmt::format("--view: expected front, side, top or three-quarter, got '{}'", text));
  return Status::Ok();
}

const char* ViewName(View view) {
  switch (view) {
    case View::kFront: return "front";
    case View::kSide: return "side";
    case View::kTop: return "top";
    case View::kThreeQuarter: return "three-quarter";
  }
  return "?";
}

Status ValidateScene(const Scene& scene) {
  if (scene.tracks.empty() || scene.tracks.size() > 2) {
    return Status::Error(fmt::format("render: expected 1 or 2 skeletons, got {}", scene.tracks.size()));
  }
  const size_t frames = scene.frame_numbers.size();
  if (frames == 0) return Status::Error("render: no frames to draw");
  if (!scene.error_deg.empty() && scene.error_deg.size() != frames) {
    return Status::Error("render: one error value per frame expected");
  }
  for (const Track& track : scene.tracks) {
    const int n = track.skeleton.size();
    if (n == 0) return Status::Error(fmt::format("render: '{}' has no joints", track.label));
    if (track.world_from_joint.size() != frames) {
      return Status::Error(fmt::format("render: '{}' has {} poses for {} frames", track.label,
                                       track.world_from_joint.size(), frames));
    }
    if (!track.drawn.empty() && static_cast<int>(track.drawn.size()) != n) {
      return Status::Error(fmt::format("render: '{}': one drawn flag per joint expected", track.label));
    }
    if (!track.sides.empty() && static_cast<int>(track.sides.size()) != n) {
      return Status::Error(fmt::format("render: '{}': one side per joint expected", track.label));
    }
    if (!std::isfinite(track.scale) || track.scale <= 0) {
      return Status::Error(fmt::format("render: '{}': scale must be positive", track.label));
    }
    for (size_t f = 0; f < frames; ++f) {
      if (static_cast<int>(track.world_from_joint[f].size()) != n) {
        return Status::Error(fmt::format("render: '{}' frame {}: one transform per joint expected", track.label,
                                         scene.frame_numbers[f]));
      }
      for (const Transform& t : track.world_from_joint[f]) {
        if (!t.translation.allFinite() || !t.rotation.coeffs().allFinite()) {
          return Status::Error(fmt::format("render: '{}' frame {}: pose is not finite (NaN or infinity)",
                                           track.label, scene.frame_numbers[f]));
        }
      }
    }
  }
  return Status::Ok();
}

namespace {

const DrawModule* LoadDrawModule(const char* purpose, Status* status) {
  const void* table = nullptr;
  *status = LoadModuleTable(kDrawModuleFile, kDrawFactory, sizeof(DrawModule), purpose, &table);
  return status->ok() ? static_cast<const DrawModule*>(table) : nullptr;
}

}  // namespace

Status RenderPngToBytes(const Scene& scene, const RenderOptions& options, std::string* png_bytes,
                        DrawnGeometry* geometry) {
  Status status;
  const DrawModule* draw = LoadDrawModule("drawing a PNG", &status);
  return draw ? draw->png(scene, options, png_bytes, geometry) : status;
}

Status RenderGifToBytes(const Scene& scene, const RenderOptions& options, std::string* gif_bytes,
                        DrawnGeometry* geometry) {
  Status status;
  const DrawModule* draw = LoadDrawModule("drawing a GIF", &status);
  return draw ? draw->gif(scene, options, gif_bytes, geometry) : status;
}

Status RenderToFile(const Scene& scene, const RenderOptions& options, const std::string& path,
                    DrawnGeometry* geometry) {
  std::string lower = path;
  std::transform(lower.begin(), lower.end(), lower.begin(), [](unsigned char c) { return std::tolower(c); });
  auto ends_with = [&](const std::string& suffix) {
    return lower.size() >= suffix.size() && lower.compare(lower.size() - suffix.size(), suffix.size(), suffix) == 0;
  };
  std::string bytes;
  Status status;
  if (ends_with(".png")) {
    status = RenderPngToBytes(scene, options, &bytes, geometry);
  } else if (ends_with(".gif")) {
    status = RenderGifToBytes(scene, options, &bytes, geometry);
  } else {
    return Status::Error(fmt::format("{}: expected an output ending in .png or .gif", path));
  }
  if (!status.ok()) return status;
  return WriteFileAtomic(path, bytes);
}

}  // namespace bvhfit::render
