#include "cfg/root_path.h"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>

namespace bvhfit {
namespace {

Vec3 Horizontal(const Vec3& v, const Vec3& up) { return v - v.dot(up) * up; }

double Smoothstep(double x) {
  x = std::clamp(x, 0.0, 1.0);
  return x * x * (3.0 - 2.0 * x);
}

// Whether frames f and f + 1 both lie in one of `intervals` (sorted).
bool HeldOver(const std::vector<ContactInterval>& intervals, std::int64_t f) {
  auto it = std::upper_bound(intervals.begin(), intervals.end(), f,
                             [](std::int64_t x, const ContactInterval& i) { return x < i.first; });
  if (it == intervals.begin()) return false;
  --it;
  return f >= it->first && f + 1 <= it->last;
}

// The node's ancestors and itself, root first.
std::vector<int> ChainFromRoot(const Skeleton& rig, int node) {
  std::vector<int> chain;
  for (int a = node; a != kNoParent; a = rig.parents[a]) chain.push_back(a);
  std::reverse(chain.begin(), chain.end());
  return chain;
}

}  // namespace

bool ParseStrideMode(const std::string& text, StrideMode* mode) {
  if (text == "feet") *mode = StrideMode::kFeet;
  else if (text == "scaled") *mode = StrideMode::kScaled;
  else return false;
  return true;
}

std::vector<Vec3> StrideOffsets(const std::vector<std::vector<Vec3>>& foot_paths_world,
                                const std::vector<std::vector<Vec3>>& followed_paths_world,
                                const std::vector<std::vector<ContactInterval>>& contacts, const Vec3& up,
                                std::int64_t blend_frames) {
  const size_t legs = std::min({foot_paths_world.size(), followed_paths_world.size(), contacts.size()});
  const std::int64_t n = legs == 0 ? 0 : static_cast<std::int64_t>(foot_paths_world[0].size());
  std::vector<Vec3> offset(static_cast<size_t>(n), Vec3::Zero());
  if (n < 2) return offset;
  // step[f]: the correction's displacement from frame f to f + 1. Where a foot is held,
  // the followed path's horizontal displacement minus the foot's (the mean over the held
  // feet), so the foot moves as the followed one.
  std::vector<Vec3> step(static_cast<size_t>(n - 1), Vec3::Zero());
  std::vector<char> held(static_cast<size_t>(n - 1), 0);
  for (std::int64_t f = 0; f + 1 < n; ++f) {
    Vec3 sum = Vec3::Zero();
    int count = 0;
    for (size_t i = 0; i < legs; ++i) {
      if (!HeldOver(contacts[i], f)) continue;
      const Vec3 followed = followed_paths_world[i][f + 1] - followed_paths_world[i][f];
      sum += Horizontal(followed - (foot_paths_world[i][f + 1] - foot_paths_world[i][f]), up);
      ++count;
    }
    if (count > 0) step[f] = sum / count, held[f] = 1;
  }
  // Between held steps the correction of the nearest held step on each side fades out
  // (smoothstep over blend_frames); in a gap shorter than two blends the two are weighted
  // and normalised, so the correction's velocity is continuous everywhere.
  std::vector<std::int64_t> previous(static_cast<size_t>(n - 1), -1), next(static_cast<size_t>(n - 1), -1);
  for (std::int64_t f = 0, last = -1; f + 1 < n; ++f) {
    if (held[f]) last = f;
    previous[f] = last;
  }
  for (std::int64_t f = n - 2, last = -1; f >= 0; --f) {
    if (held[f]) last = f;
    next[f] = last;
  }
  const double span = static_cast<double>(std::max<std::int64_t>(1, blend_frames) + 1);
  for (std::int64_t f = 0; f + 1 < n; ++f) {
    if (held[f]) continue;
    double wa = 0.0, wb = 0.0;
    if (previous[f] >= 0) wa = Smoothstep(1.0 - static_cast<double>(f - previous[f]) / span);
    if (next[f] >= 0) wb = Smoothstep(1.0 - static_cast<double>(next[f] - f) / span);
    const double total = std::max(1.0, wa + wb);
    Vec3 d = Vec3::Zero();
    if (wa > 0.0) d += wa * step[previous[f]];
    if (wb > 0.0) d += wb * step[next[f]];
    step[f] = d / total;
  }
  for (std::int64_t f = 0; f + 1 < n; ++f) offset[f + 1] = offset[f] + step[f];
  return offset;
}

Status BuildStridePath(const RawBvh& source, const Rig& target, const Cfg& cfg, const ApplyOptions& apply,
                       const SourceContacts& contacts, const std::vector<LegChain>& legs, const Vec3& up,
                       const StrideOptions& options, StridePath* out, const TargetMotion* uncorrected) {
  *out = StridePath{};
  const Skeleton& rig = target.skeleton;
  const int translation_node = RootTranslationNode(source, cfg, apply);
  for (int j = 0; j < rig.size(); ++j) {
    const int p = rig.parents[j];
    const bool top_level_moving = p == kNoParent && j == translation_node;
    const bool below_still_top = p != kNoParent && rig.parents[p] == kNoParent && p != translation_node;
    if (top_level_moving || below_still_top) out->shifted.push_back(j);
  }
  out->parents = rig.parents;
  std::vector<std::vector<int>> chains;
  std::vector<std::vector<ContactInterval>> intervals;
  std::vector<const FootContacts*> feet;
  for (size_t i = 0; i < legs.size() && i < contacts.feet.size(); ++i) {
    if (legs[i].foot < 0) continue;
    if (legs[i].foot >= rig.size()) {
      return Status::Error(fmt::format("--stride feet: leg '{}' names a node {} does not have", legs[i].name,
                                       target.path));
    }
    chains.push_back(ChainFromRoot(rig, legs[i].foot));
    feet.push_back(&contacts.feet[i]);
    intervals.push_back(contacts.feet[i].planted());
    out->contacts += static_cast<int>(intervals.back().size());
  }
  out->legs = static_cast<int>(chains.size());
  const std::int64_t n = source.num_frames;
  if (chains.empty() || n < 2 || !(source.frame_time_s > 0)) {
    out->offset_world.assign(static_cast<size_t>(std::max<std::int64_t>(0, n)), Vec3::Zero());
    return Status::Ok();
  }
  // The output as it is before the hooks: the caller's frames when it has them, else applied here.
  const bool prepared = uncorrected && uncorrected->num_frames == n && uncorrected->num_nodes == rig.size() &&
                        uncorrected->local.size() >= static_cast<size_t>(n) * static_cast<size_t>(rig.size());
  ApplyPlan plan;
  if (!prepared) {
    ApplyOptions without_hooks = apply;
    without_hooks.after_frame = nullptr;
    plan = MakeApplyPlan(source, target, cfg, without_hooks);
  }
  ApplyScratch scratch;
  std::vector<Transform> local(rig.size());
  std::vector<std::vector<Vec3>> paths(chains.size(), std::vector<Vec3>(static_cast<size_t>(n)));
  for (std::int64_t f = 0; f < n; ++f) {
    const Transform* frame_local = local.data();
    if (prepared) {
      frame_local = uncorrected->Frame(f);
    } else {
      ApplyPlannedFrame(plan, source, f, &scratch, local.data());
    }
    for (size_t i = 0; i < chains.size(); ++i) {
      Transform world = Transform::Identity();
      for (int a : chains[i]) world = world * frame_local[a];
      paths[i][f] = world.translation;
    }
  }
  // The source's ankles where the root line puts the source: C * p * scale.
  std::vector<std::vector<Vec3>> followed(chains.size(), std::vector<Vec3>(static_cast<size_t>(n)));
  for (size_t i = 0; i < chains.size(); ++i) {
    const std::vector<Vec3> ankle = options.hold_still ? std::vector<Vec3>() : AnklePath(source, *feet[i]);
    for (std::int64_t f = 0; f < n; ++f) {
      followed[i][f] = options.hold_still ? Vec3::Zero()
                                          : Vec3(apply.target_from_source_axes * ankle[f] * apply.scale);
    }
  }
  const Vec3 unit_up = up.normalized();
  const std::int64_t blend_frames = std::max<std::int64_t>(1, std::llround(options.blend_s / source.frame_time_s));
  out->offset_world = StrideOffsets(paths, followed, intervals, unit_up, blend_frames);
  return Status::Ok();
}

void ApplyStridePath(const StridePath& path, std::int64_t frame, std::vector<Transform>* target_local) {
  if (frame < 0 || frame >= static_cast<std::int64_t>(path.offset_world.size())) return;
  const Vec3& offset = path.offset_world[frame];
  std::vector<Transform>& local = *target_local;
  // A shifted node's parent is top-level (or there is none): its local rotation is its world one.
  for (int j : path.shifted) {
    const int p = path.parents[j];
    local[j].translation += p == kNoParent ? offset : Vec3(local[p].rotation.conjugate() * offset);
  }
}

}  // namespace bvhfit
