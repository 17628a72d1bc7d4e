// The limb-direction error of a retarget (STYLE.md point 11): how far, in degrees, each
// mapped target limb points away from the source limb that drives it, in world space and
// in the target's axes. Shared by `render` (the number under each frame) and `check`.
#pragma once

#include <vector>

#include "cfg/cfg.h"
#include "src/conventions.h"
#include "src/skeleton.h"

namespace bvhfit {

// One limb a cfg defines: cfg line `line` (source S, target T) and a cfg line `child_line`
// (S', T') whose target T' has T as its nearest mapped target ancestor. The target limb is
// T -> T', the source limb S -> S'.
struct CfgLimb {
  int line = -1, child_line = -1;          // indices into cfg.lines
  int source_from = -1, source_to = -1;    // S, S'  (source joint indices)
  int target_from = -1, target_to = -1;    // T, T'  (target node indices)
};

// Every limb of the cfg, in cfg line order, then child line order. Lines whose target is
// out of range of `target` are skipped (validate the cfg first for a message).
std::vector<CfgLimb> CfgLimbs(const Cfg& cfg, const Skeleton& target);

// Per cfg line (same length as cfg.lines), degrees in [0, 180]: the mean, over the limbs
// starting at that line, of the angle between the target limb direction
// (target_world[T'] - target_world[T]) and the source limb direction taken into target axes
// (target_from_source_axes * (source_world[S'] - source_world[S])).
// NaN for a line with no limb, or whose limbs are all degenerate: a limb shorter than 1e-6
// of the longest limb of its skeleton in this frame has no direction (CMU's zero-OFFSET
// LHipJoint), so it is skipped rather than counted as a perfect 0.
// Inputs are world_from_joint of one frame: source in its own axes, target in its own; only
// translations are used, so the scale between them does not matter.
std::vector<double> PerLineLimbErrorDeg(const Cfg& cfg, const Skeleton& target, const Mat3& target_from_source_axes,
                                        const std::vector<Transform>& source_world_from_joint,
                                        const std::vector<Transform>& target_world_from_node);

// Same, with the limbs computed once (for many frames).
std::vector<double> PerLineLimbErrorDeg(const Cfg& cfg, const std::vector<CfgLimb>& limbs,
                                        const Mat3& target_from_source_axes,
                                        const std::vector<Transform>& source_world_from_joint,
                                        const std::vector<Transform>& target_world_from_node);

// Mean of the finite values, NaN when there are none.
double MeanFiniteDeg(const std::vector<double>& values_deg);

}  // namespace bvhfit
