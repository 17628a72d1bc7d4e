// Feet measures of a retarget (issue 20), per foot, for the source and the target:
//  - planted-foot slide: the horizontal speed of the foot (ankle) point over the frames of
//    the SOURCE's contacts (src/contacts.h: both a frame and the next inside one contact),
//    in leg lengths per second of that side; mean and max;
//  - floor penetration: how far a foot point (ankle, toe) is below where it stands on the
//    floor (the floor plus the point's clearance: source: the contact clearance; target:
//    its rest height above the rest floor), in leg lengths; max over frames and points.
// NaN = not measured (no contact for the slide, no foot), never 0.
#pragma once

#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "cfg/apply.h"
#include "cfg/cfg.h"
#include "cfg/foot_plant.h"
#include "src/contacts.h"
#include "src/rig.h"

namespace bvhfit {

struct FootSideMeasure {
  double slide_mean_leg_per_s = std::numeric_limits<double>::quiet_NaN();
  double slide_max_leg_per_s = std::numeric_limits<double>::quiet_NaN();
  double penetration_max_leg = std::numeric_limits<double>::quiet_NaN();
  std::int64_t slide_frames = 0;  // frame pairs the slide was measured on
};

struct FootMeasure {
  std::string name;
  FootSideMeasure source, target;
};

// Where the target's floor is and how long its legs are, in target world units.
struct TargetFeetFrame {
  Vec3 up = Vec3::UnitY();
  double floor_height = 0.0;  // along up
  double leg_length = 0.0;
};

// up = GuessUpAxis, leg = EstimateLegLength (src/rig_measure.h), floor = the source's
// floor (source units along +Y) carried into the target's world: C * (0, floor, 0) * scale
// along up. The root is C * p * scale (+ the --floor offset), so that is where the source's
// floor lands; --floor source lifts the rig so its rest floor stands on it.
TargetFeetFrame TargetFeetFrameFor(const Rig& rig, double source_floor_height, const ApplyOptions& apply);

// The source's feet and the target's legs from mapped pairs with roles (heuristics/
// mapping.h: Left/Right UpperLeg, LowerLeg, Foot, Toes; `roles[i]` for `pairs[i]`): the
// foot's toe point is the Toes joint, else the foot's End Site, else its only child.
// Legs without a Foot pair are left out.
void FeetOfPairs(const Skeleton& source, const std::vector<int>& pair_source, const std::vector<int>& pair_target,
                 const std::vector<std::string>& roles, std::vector<SourceFoot>* feet, std::vector<LegChain>* source_legs,
                 std::vector<LegChain>* target_legs);

// Applies `cfg` with `apply` (its after_frame hook included: a planted run measures the
// planted motion) at up to `max_frames` evenly spaced frames (0: every frame); the slide
// needs the frame after each sampled contact frame too. legs[i] are the target nodes of
// contacts.feet[i] (TargetChainOf). Fails only when the cfg does not fit the rig.
Status MeasureFeet(const RawBvh& source, const SourceContacts& contacts, const Rig& target, const Cfg& cfg,
                   const ApplyOptions& apply, const std::vector<LegChain>& legs, const TargetFeetFrame& frame,
                   std::int64_t max_frames, std::vector<FootMeasure>* out);

// Everything above from mapped pairs (FeetOfPairs), the source's contacts with the
// default thresholds and its leg length (EstimateLegLength along +Y). `why_not` says why
// nothing was measured (no feet, no leg length) when *out stays empty.
Status MeasureFeetOfPairs(const RawBvh& source, const Rig& target, const Cfg& cfg, const ApplyOptions& apply,
                          const std::vector<int>& pair_source, const std::vector<int>& pair_target,
                          const std::vector<std::string>& roles, std::int64_t max_frames, std::vector<FootMeasure>* out,
                          std::string* why_not);

// MeasureFeetOfPairs in two steps (issue 16), for a caller that has the source and the
// pairs before the cfg's apply options are chosen (retarget prepares it on its second core,
// in PrepareMeasure, while the floor and feet are chosen): PrepareFeetOfPairs does all that
// needs neither the cfg nor ApplyOptions (the feet and legs of the pairs, the source's
// contacts, the paths of its foot points); MeasurePreparedFeet applies through a plan made
// once. The two in a row are MeasureFeetOfPairs, which is made of them.
struct PreparedFeetMeasure {
  std::string why_not;  // non-empty: nothing is measured (no foot pair, no contacts), and why
  SourceContacts contacts;
  std::vector<LegChain> target_legs;  // one per contacts.feet (FeetOfPairs' target legs)
  // FootPointPaths of the first min(target_legs, contacts.feet) feet: [foot][0 ankle, 1 toe][frame].
  std::vector<std::vector<std::vector<Vec3>>> source_paths;
};
// `frames` (optional): MakeBvhLocalFrames(source), read instead of its channels (the same result).
PreparedFeetMeasure PrepareFeetOfPairs(const RawBvh& source, const std::vector<int>& pair_source,
                                       const std::vector<int>& pair_target, const std::vector<std::string>& roles,
                                       const BvhLocalFrames* frames = nullptr);
// `plan`: MakeApplyPlan(source, target, cfg, apply) of a cfg ValidateCfg accepted for both;
// `prepared`: PrepareFeetOfPairs of this source. *why_not = prepared.why_not when *out stays
// empty for that reason. `written` (optional): every frame as `plan` applies it, hooks
// included (what the writer writes), read instead of applying the frames again.
Status MeasurePreparedFeet(const RawBvh& source, const Rig& target, const ApplyPlan& plan, const ApplyOptions& apply,
                           const PreparedFeetMeasure& prepared, std::int64_t max_frames, std::vector<FootMeasure>* out,
                           std::string* why_not, const TargetMotion* written = nullptr);

// "left: slide source 0.012 / target 0.034 leg/s (max ..), penetration source 0.000 / target 0.012 leg"
std::string FormatFootMeasure(const FootMeasure& foot);

}  // namespace bvhfit
