#include "cfg/foot_measure.h"

#include <algorithm>
#include <cmath>
#include <tuple>

#include <fmt/format.h>

#include "cfg/apply_frames.h"
#include "src/rig_measure.h"

namespace bvhfit {
namespace {

// Index of the contact holding `frame`, or -1.
int ContactOf(const std::vector<ContactInterval>& intervals, std::int64_t frame) {
  for (size_t k = 0; k < intervals.size(); ++k) {
    if (frame >= intervals[k].first && frame <= intervals[k].last) return static_cast<int>(k);
  }
  return -1;
}

struct Accumulator {
  double slide_sum = 0.0, slide_max = 0.0, penetration_max = 0.0;
  std::int64_t slide_frames = 0, penetration_frames = 0;

  void Slide(double v) {
    slide_sum += v;
    slide_max = std::max(slide_max, v);
    ++slide_frames;
  }
  void Penetration(double depth) {
    penetration_max = std::max(penetration_max, depth);
    ++penetration_frames;
  }
  FootSideMeasure Result() const {
    FootSideMeasure m;
    if (slide_frames > 0) {
      m.slide_mean_leg_per_s = slide_sum / static_cast<double>(slide_frames);
      m.slide_max_leg_per_s = slide_max;
      m.slide_frames = slide_frames;
    }
    if (penetration_frames > 0) m.penetration_max_leg = penetration_max;
    return m;
  }
};

Vec3 Horizontal(const Vec3& v, const Vec3& up) { return v - v.dot(up) * up; }

using FootPaths = std::vector<std::vector<std::vector<Vec3>>>;

// MeasureFeet's work once the cfg is known valid: the target applied through `plan` (made
// once for the clip, not per frame), the source's foot points from `paths`
// (FootPointPaths of the first num_feet feet of `contacts`).
void MeasureFeetThroughPlan(const RawBvh& source, const SourceContacts& contacts, const FootPaths& paths,
                            const Rig& target, const ApplyPlan& plan, const std::vector<LegChain>& legs,
                            const TargetFeetFrame& frame, std::int64_t max_frames, std::vector<FootMeasure>* out,
                            const TargetMotion* written = nullptr) {
  out->clear();
  const size_t num_feet = std::min(legs.size(), contacts.feet.size());
  if (num_feet == 0 || source.num_frames < 1 || !(contacts.leg_length > 0)) return;
  const Skeleton& rig = target.skeleton;
  const Vec3 up = frame.up.normalized();
  const std::int64_t n = source.num_frames;
  const std::int64_t step = max_frames > 0 ? std::max<std::int64_t>(1, (n + max_frames - 1) / max_frames) : 1;
  const std::vector<Transform> rest_world = RestWorld(rig);
  const double rest_floor = RestFloorHeight(target, up);
  std::vector<Accumulator> src(num_feet), tgt(num_feet);
  std::vector<double> target_clearance_foot(num_feet), target_clearance_toe(num_feet);
  for (size_t i = 0; i < num_feet; ++i) {
    if (legs[i].foot >= 0) target_clearance_foot[i] = rest_world[legs[i].foot].translation.dot(up) - rest_floor;
    if (legs[i].toe >= 0) target_clearance_toe[i] = rest_world[legs[i].toe].translation.dot(up) - rest_floor;
  }
  const double dt = source.frame_time_s;
  ApplyScratch scratch;
  std::vector<Transform> local(plan.target_rest_local.size()), world, next_world;
  for (std::int64_t f = 0; f < n; f += step) {
    bool need_next = false;
    for (size_t i = 0; i < num_feet; ++i) {
      const int c = ContactOf(contacts.feet[i].planted(), f);
      need_next |= c >= 0 && f + 1 <= contacts.feet[i].planted()[c].last;
    }
    PlannedOrWrittenFrame(plan, source, written, f, &scratch, local.data());
    LocalToWorld(rig, local, &world);
    if (need_next) {
      PlannedOrWrittenFrame(plan, source, written, f + 1, &scratch, local.data());
      LocalToWorld(rig, local, &next_world);
    }
    for (size_t i = 0; i < num_feet; ++i) {
      const FootContacts& fc = contacts.feet[i];
      const int c = ContactOf(fc.planted(), f);
      const bool slide = c >= 0 && f + 1 <= fc.planted()[c].last;
      const Vec3& a0 = paths[i][0][f];
      const Vec3& t0 = paths[i][1][f];
      const double floor_s = contacts.floor_height;
      src[i].Penetration(std::max({0.0, floor_s + fc.ankle_clearance - a0.y(), floor_s + fc.toe_clearance - t0.y()}) /
                         contacts.leg_length);
      if (slide) {
        src[i].Slide(Horizontal(paths[i][0][f + 1] - a0, Vec3::UnitY()).norm() / dt / contacts.leg_length);
      }
      const LegChain& leg = legs[i];
      if (leg.foot < 0 || !(frame.leg_length > 0)) continue;
      double depth = frame.floor_height + target_clearance_foot[i] - world[leg.foot].translation.dot(up);
      if (leg.toe >= 0) {
        depth = std::max(depth, frame.floor_height + target_clearance_toe[i] - world[leg.toe].translation.dot(up));
      }
      tgt[i].Penetration(std::max(0.0, depth) / frame.leg_length);
      if (slide) {
        const Vec3 move = next_world[leg.foot].translation - world[leg.foot].translation;
        tgt[i].Slide(Horizontal(move, up).norm() / dt / frame.leg_length);
      }
    }
  }
  for (size_t i = 0; i < num_feet; ++i) {
    FootMeasure m;
    m.name = contacts.feet[i].name;
    m.source = src[i].Result();
    m.target = tgt[i].Result();
    out->push_back(m);
  }
}

// The feet whose points are followed: the first min(legs, contacts.feet) of contacts.
std::vector<SourceFoot> MeasuredFeet(const SourceContacts& contacts, const std::vector<LegChain>& legs) {
  std::vector<SourceFoot> feet;
  for (size_t i = 0; i < std::min(legs.size(), contacts.feet.size()); ++i) feet.push_back(contacts.feet[i].foot);
  return feet;
}

}  // namespace

Status MeasureFeet(const RawBvh& source, const SourceContacts& contacts, const Rig& target, const Cfg& cfg,
                   const ApplyOptions& apply, const std::vector<LegChain>& legs, const TargetFeetFrame& frame,
                   std::int64_t max_frames, std::vector<FootMeasure>* out) {
  out->clear();
  if (Status s = ValidateCfg(cfg, source, target, "cfg"); !s) return s;
  if (std::min(legs.size(), contacts.feet.size()) == 0 || source.num_frames < 1 || !(contacts.leg_length > 0)) {
    return Status::Ok();
  }
  const ApplyPlan plan = MakeApplyPlan(source, target, cfg, apply);
  MeasureFeetThroughPlan(source, contacts, FootPointPaths(source, MeasuredFeet(contacts, legs)), target, plan, legs,
                         frame, max_frames, out);
  return Status::Ok();
}

TargetFeetFrame TargetFeetFrameFor(const Rig& rig, double source_floor_height, const ApplyOptions& apply) {
  TargetFeetFrame frame;
  frame.up = GuessUpAxis(rig.skeleton);  // the axis --floor source lifts along
  frame.leg_length = EstimateLegLength(rig.skeleton, frame.up);
  frame.floor_height = (apply.target_from_source_axes * Vec3(0, source_floor_height, 0) * apply.scale).dot(frame.up);
  return frame;
}

void FeetOfPairs(const Skeleton& source, const std::vector<int>& pair_source, const std::vector<int>& pair_target,
                 const std::vector<std::string>& roles, std::vector<SourceFoot>* feet, std::vector<LegChain>* source_legs,
                 std::vector<LegChain>* target_legs) {
  feet->clear();
  source_legs->clear();
  target_legs->clear();
  for (const char* side : {"Left", "Right"}) {
    const std::string s = side;
    LegChain src, tgt;
    src.name = tgt.name = s == "Left" ? "left" : "right";
    for (size_t i = 0; i < roles.size() && i < pair_source.size() && i < pair_target.size(); ++i) {
      const bool in_range = pair_source[i] >= 0 && pair_source[i] < source.size();
      if (!in_range) continue;
      for (auto [role, a, b] : {std::tuple{s + "UpperLeg", &src.upper, &tgt.upper},
                                std::tuple{s + "LowerLeg", &src.lower, &tgt.lower}, std::tuple{s + "Foot", &src.foot, &tgt.foot},
                                std::tuple{s + "Toes", &src.toe, &tgt.toe}}) {
        if (roles[i] == role) *a = pair_source[i], *b = pair_target[i];
      }
    }
    if (src.foot < 0) continue;
    SourceFoot foot;
    foot.name = src.name;
    foot.ankle = FootPoint{src.foot, Vec3::Zero()};
    const std::vector<int> children = source.Children(src.foot);
    if (src.toe >= 0) {
      foot.toe = FootPoint{src.toe, Vec3::Zero()};
    } else if (src.foot < static_cast<int>(source.end_sites.size()) && !source.end_sites[src.foot].empty()) {
      foot.toe = FootPoint{src.foot, source.end_sites[src.foot].front()};
    } else if (children.size() == 1) {
      foot.toe = FootPoint{children.front(), Vec3::Zero()};
    }
    feet->push_back(foot);
    source_legs->push_back(src);
    target_legs->push_back(tgt);
  }
}

PreparedFeetMeasure PrepareFeetOfPairs(const RawBvh& source, const std::vector<int>& pair_source,
                                       const std::vector<int>& pair_target, const std::vector<std::string>& roles,
                                       const BvhLocalFrames* frames) {
  PreparedFeetMeasure p;
  const Skeleton skeleton = BvhSkeleton(source);
  std::vector<SourceFoot> feet;
  std::vector<LegChain> source_legs;
  FeetOfPairs(skeleton, pair_source, pair_target, roles, &feet, &source_legs, &p.target_legs);
  if (feet.empty()) {
    p.why_not = "no mapped pair has the role of a foot (LeftFoot/RightFoot)";
    return p;
  }
  if (Status s = DetectSourceContacts(source, feet, EstimateLegLength(skeleton, Vec3::UnitY()), ContactThresholds{},
                                      &p.contacts, frames);
      !s) {
    p.why_not = s.message();
    return p;
  }
  if (source.num_frames >= 1 && p.contacts.leg_length > 0) {
    p.source_paths = FootPointPaths(source, MeasuredFeet(p.contacts, p.target_legs), frames);
  }
  return p;
}

Status MeasurePreparedFeet(const RawBvh& source, const Rig& target, const ApplyPlan& plan, const ApplyOptions& apply,
                           const PreparedFeetMeasure& prepared, std::int64_t max_frames, std::vector<FootMeasure>* out,
                           std::string* why_not, const TargetMotion* written) {
  out->clear();
  if (!prepared.why_not.empty()) {
    *why_not = prepared.why_not;
    return Status::Ok();
  }
  MeasureFeetThroughPlan(source, prepared.contacts, prepared.source_paths, target, plan, prepared.target_legs,
                         TargetFeetFrameFor(target, prepared.contacts.floor_height, apply), max_frames, out, written);
  return Status::Ok();
}

Status MeasureFeetOfPairs(const RawBvh& source, const Rig& target, const Cfg& cfg, const ApplyOptions& apply,
                          const std::vector<int>& pair_source, const std::vector<int>& pair_target,
                          const std::vector<std::string>& roles, std::int64_t max_frames, std::vector<FootMeasure>* out,
                          std::string* why_not) {
  out->clear();
  const PreparedFeetMeasure prepared = PrepareFeetOfPairs(source, pair_source, pair_target, roles);
  if (!prepared.why_not.empty()) {
    *why_not = prepared.why_not;
    return Status::Ok();
  }
  if (Status s = ValidateCfg(cfg, source, target, "cfg"); !s) return s;
  const ApplyPlan plan = MakeApplyPlan(source, target, cfg, apply);
  return MeasurePreparedFeet(source, target, plan, apply, prepared, max_frames, out, why_not);
}

namespace {

std::string Num(double v, const char* unit) {
  return std::isfinite(v) ? fmt::format("{:.4f}{}", v, unit) : std::string("not measured");
}

}  // namespace

std::string FormatFootMeasure(const FootMeasure& foot) {
  const char* none = " (no contact)";
  return fmt::format(
      "{}: planted slide source {} / target {} leg/s (max {} / {}){}; penetration max source {} / target {} leg",
      foot.name, Num(foot.source.slide_mean_leg_per_s, ""), Num(foot.target.slide_mean_leg_per_s, ""),
      Num(foot.source.slide_max_leg_per_s, ""), Num(foot.target.slide_max_leg_per_s, ""),
      foot.source.slide_frames == 0 ? none : "", Num(foot.source.penetration_max_leg, ""),
      Num(foot.target.penetration_max_leg, ""));
}

}  // namespace bvhfit
