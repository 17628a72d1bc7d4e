#include "src/contacts.h"
#include "src/bvh_frames.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <fmt/format.h>

namespace bvhfit {

std::vector<ContactInterval> DetectContacts(const std::vector<double>& height_leg_lengths,
                                            const std::vector<double>& speed_leg_lengths_per_s, double frame_time_s,
                                            const ContactThresholds& thresholds) {
  std::vector<ContactInterval> out;
  const size_t n = std::min(height_leg_lengths.size(), speed_leg_lengths_per_s.size());
  const double enter_h = thresholds.height_leg_lengths, enter_v = thresholds.speed_leg_lengths_per_s;
  const double leave_h = enter_h * thresholds.release_factor, leave_v = enter_v * thresholds.release_factor;
  const auto min_frames = static_cast<std::int64_t>(std::ceil(thresholds.min_duration_s / frame_time_s - 1e-9));
  bool planted = false;
  std::int64_t start = 0;
  auto close = [&](std::int64_t last) {
    if (last - start + 1 >= std::max<std::int64_t>(1, min_frames)) out.push_back({start, last});
  };
  for (size_t i = 0; i < n; ++i) {
    const double h = height_leg_lengths[i], v = speed_leg_lengths_per_s[i];
    const auto f = static_cast<std::int64_t>(i);
    if (!planted && h < enter_h && v < enter_v) {
      planted = true;
      start = f;
    } else if (planted && !(h < leave_h && v < leave_v)) {
      planted = false;
      close(f - 1);
    }
  }
  if (planted) close(static_cast<std::int64_t>(n) - 1);
  return out;
}

std::vector<double> PathSpeeds(const std::vector<Vec3>& positions, double frame_time_s, int half_window) {
  const auto n = static_cast<std::int64_t>(positions.size());
  std::vector<double> speeds(positions.size(), 0.0);
  for (std::int64_t f = 0; f < n; ++f) {
    const std::int64_t a = std::max<std::int64_t>(0, f - half_window);
    const std::int64_t b = std::min<std::int64_t>(n - 1, f + half_window);
    if (b > a) speeds[f] = (positions[b] - positions[a]).norm() / (static_cast<double>(b - a) * frame_time_s);
  }
  return speeds;
}

double Quantile(std::vector<double> values, double p) {
  if (values.empty()) return std::numeric_limits<double>::quiet_NaN();
  const auto k = static_cast<size_t>(std::clamp(p, 0.0, 1.0) * static_cast<double>(values.size() - 1));
  std::nth_element(values.begin(), values.begin() + static_cast<std::ptrdiff_t>(k), values.end());
  return values[k];
}

bool InContact(const std::vector<ContactInterval>& intervals, std::int64_t frame) {
  auto it = std::upper_bound(intervals.begin(), intervals.end(), frame,
                             [](std::int64_t f, const ContactInterval& c) { return f < c.first; });
  return it != intervals.begin() && frame <= std::prev(it)->last;
}

std::vector<std::vector<std::vector<Vec3>>> FootPointPaths(const RawBvh& source, const std::vector<SourceFoot>& feet,
                                                           const BvhLocalFrames* frames) {
  const bool made = frames && frames->Fits(source);
  std::vector<std::vector<std::vector<Vec3>>> paths(feet.size(), std::vector<std::vector<Vec3>>(2));
  for (auto& p : paths) {
    for (auto& q : p) q.reserve(static_cast<size_t>(source.num_frames));
  }
  std::vector<Transform> world;
  for (std::int64_t f = 0; f < source.num_frames; ++f) {
    if (made) {
      BvhFrameWorldFrom(source, *frames, f, &world);
    } else {
      BvhFrameWorld(source, f, &world);
    }
    for (size_t i = 0; i < feet.size(); ++i) {
      const Vec3 ankle = world[feet[i].ankle.joint].Apply(feet[i].ankle.local);
      paths[i][0].push_back(ankle);
      paths[i][1].push_back(feet[i].toe.joint >= 0 ? world[feet[i].toe.joint].Apply(feet[i].toe.local) : ankle);
    }
  }
  return paths;
}

std::vector<Vec3> AnklePath(const RawBvh& source, const FootContacts& foot) {
  if (static_cast<std::int64_t>(foot.ankle_path.size()) == source.num_frames) return foot.ankle_path;
  return FootPointPaths(source, {foot.foot})[0][0];
}

namespace {

// Heights above the floor minus `clearance`, in leg lengths.
std::vector<double> HeightsAbove(const std::vector<Vec3>& path, double floor, double clearance, double leg_length) {
  std::vector<double> h(path.size());
  for (size_t f = 0; f < path.size(); ++f) h[f] = (path[f].y() - floor - clearance) / leg_length;
  return h;
}

std::vector<double> Scaled(std::vector<double> v, double factor) {
  for (double& x : v) x *= factor;
  return v;
}

}  // namespace

Status DetectSourceContacts(const RawBvh& source, const std::vector<SourceFoot>& feet, double leg_length,
                            const ContactThresholds& thresholds, SourceContacts* out, const BvhLocalFrames* frames) {
  *out = SourceContacts{};
  if (!(leg_length > 0) || !std::isfinite(leg_length)) {
    return Status::Error("foot contacts: the source's leg length could not be measured; expected a humanoid with legs");
  }
  if (!(source.frame_time_s > 0)) return Status::Error("foot contacts: expected a positive frame time");
  for (const SourceFoot& foot : feet) {
    if (foot.ankle.joint < 0 || foot.ankle.joint >= source.num_joints() || foot.toe.joint >= source.num_joints()) {
      return Status::Error(fmt::format("foot contacts: foot '{}' names a joint the source does not have", foot.name));
    }
  }
  out->leg_length = leg_length;
  out->frame_time_s = source.frame_time_s;
  out->frames = source.num_frames;
  out->thresholds = thresholds;
  if (feet.empty() || source.num_frames < 1) return Status::Ok();
  const auto paths = FootPointPaths(source, feet, frames);
  std::vector<double> lowest(static_cast<size_t>(source.num_frames), std::numeric_limits<double>::infinity());
  for (const auto& foot : paths) {
    for (const auto& point : foot) {
      for (size_t f = 0; f < point.size(); ++f) lowest[f] = std::min(lowest[f], point[f].y());
    }
  }
  out->floor_height = Quantile(lowest, 0.02);
  // About 1/50 s each side: mocap at 120 fps jitters by a millimetre per frame.
  const int half_window = std::max(1, static_cast<int>(std::lround(0.02 / source.frame_time_s)));
  for (size_t i = 0; i < feet.size(); ++i) {
    FootContacts c;
    c.name = feet[i].name;
    c.foot = feet[i];
    std::vector<double> clearance(2);
    std::vector<std::vector<ContactInterval>*> intervals = {&c.ankle, &c.toe};
    for (int p = 0; p < 2; ++p) {
      std::vector<double> heights(paths[i][p].size());
      for (size_t f = 0; f < heights.size(); ++f) heights[f] = paths[i][p][f].y() - out->floor_height;
      clearance[p] = std::max(0.0, Quantile(heights, 0.05));
      if (p == 1 && feet[i].toe.joint < 0) continue;
      *intervals[p] = DetectContacts(HeightsAbove(paths[i][p], out->floor_height, clearance[p], leg_length),
                                     Scaled(PathSpeeds(paths[i][p], source.frame_time_s, half_window), 1.0 / leg_length),
                                     source.frame_time_s, thresholds);
    }
    c.ankle_clearance = clearance[0];
    c.toe_clearance = feet[i].toe.joint >= 0 ? clearance[1] : clearance[0];
    c.ankle_path = paths[i][0];
    out->feet.push_back(std::move(c));
  }
  return Status::Ok();
}

}  // namespace bvhfit
