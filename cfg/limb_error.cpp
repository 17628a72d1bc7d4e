#include "cfg/limb_error.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace bvhfit {

std::vector<CfgLimb> CfgLimbs(const Cfg& cfg, const Skeleton& target) {
  const int n = target.size();
  // Which cfg line drives each target node (the first one; a valid cfg has at most one).
  std::vector<int> line_of_node(n, -1);
  for (int i = 0; i < static_cast<int>(cfg.lines.size()); ++i) {
    const int t = cfg.lines[i].target;
    if (t >= 0 && t < n && line_of_node[t] < 0) line_of_node[t] = i;
  }
  std::vector<CfgLimb> limbs;
  for (int i = 0; i < static_cast<int>(cfg.lines.size()); ++i) {
    const int t = cfg.lines[i].target;
    if (t < 0 || t >= n || line_of_node[t] != i) continue;
    // Children in the mapped tree: mapped nodes whose nearest mapped ancestor is t.
    for (int c = t + 1; c < n; ++c) {
      if (line_of_node[c] < 0) continue;
      int a = target.parents[c];
      while (a != kNoParent && line_of_node[a] < 0) a = target.parents[a];
      if (a != t) continue;
      const CfgLine& child = cfg.lines[line_of_node[c]];
      limbs.push_back(CfgLimb{i, line_of_node[c], cfg.lines[i].source, child.source, t, c});
    }
  }
  return limbs;
}

std::vector<double> PerLineLimbErrorDeg(const Cfg& cfg, const std::vector<CfgLimb>& limbs,
                                        const Mat3& target_from_source_axes,
                                        const std::vector<Transform>& source_world_from_joint,
                                        const std::vector<Transform>& target_world_from_node) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  std::vector<double> sum(cfg.lines.size(), 0.0);
  std::vector<int> count(cfg.lines.size(), 0);
  const int num_source = static_cast<int>(source_world_from_joint.size());
  const int num_target = static_cast<int>(target_world_from_node.size());
  auto in_range = [](int i, int n) { return i >= 0 && i < n; };

  struct Seg {
    Vec3 source, target;
    int line;
  };
  std::vector<Seg> segments;
  double longest_source = 0.0, longest_target = 0.0;
  for (const CfgLimb& limb : limbs) {
    if (!in_range(limb.source_from, num_source) || !in_range(limb.source_to, num_source) ||
        !in_range(limb.target_from, num_target) || !in_range(limb.target_to, num_target) ||
        !in_range(limb.line, static_cast<int>(cfg.lines.size()))) {
      continue;
    }
    const Vec3 s = target_from_source_axes * (source_world_from_joint[limb.source_to].translation -
                                              source_world_from_joint[limb.source_from].translation);
    const Vec3 t =
        target_world_from_node[limb.target_to].translation - target_world_from_node[limb.target_from].translation;
    longest_source = std::max(longest_source, s.norm());
    longest_target = std::max(longest_target, t.norm());
    segments.push_back(Seg{s, t, limb.line});
  }
  const double min_source = 1e-6 * longest_source, min_target = 1e-6 * longest_target;
  for (const Seg& seg : segments) {
    if (seg.source.norm() <= min_source || seg.target.norm() <= min_target) continue;
    sum[seg.line] += RadToDeg(DirectionAngle(seg.target, seg.source));
    ++count[seg.line];
  }
  std::vector<double> out(cfg.lines.size(), nan);
  for (size_t i = 0; i < out.size(); ++i) {
    if (count[i] > 0) out[i] = sum[i] / count[i];
  }
  return out;
}

std::vector<double> PerLineLimbErrorDeg(const Cfg& cfg, const Skeleton& target, const Mat3& target_from_source_axes,
                                        const std::vector<Transform>& source_world_from_joint,
                                        const std::vector<Transform>& target_world_from_node) {
  return PerLineLimbErrorDeg(cfg, CfgLimbs(cfg, target), target_from_source_axes, source_world_from_joint,
                             target_world_from_node);
}

double MeanFiniteDeg(const std::vector<double>& values_deg) {
  double sum = 0.0;
  int n = 0;
  for (double v : values_deg) {
    if (std::isfinite(v)) {
      sum += v;
      ++n;
    }
  }
  return n > 0 ? sum / n : std::numeric_limits<double>::quiet_NaN();
}

}  // namespace bvhfit
