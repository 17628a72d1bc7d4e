// `--stride feet|scaled` (issues 13 and 20): the root's horizontal path of bvhfit's own
// outputs. Never in the cfg and never in --classic (Torque moves the root as the BVH does).
//
// Why: with every segment's world direction equal to the source's, the target's foot sits
// at root + sum of its own segment vectors. The root is the source's scaled by ONE factor
// (leg length ratio), but thigh, shin and foot ratios differ from it, so while the source
// foot stands still the target's foot moves by the difference of the two legs turning over
// it: a planted foot slides even though every direction is right.
//
//  - scaled: the root as the scaled source moves it (C * p * scale + the floor offset).
//  - feet (the default): the whole character is shifted horizontally, per frame, so that
//    each foot the source has planted moves horizontally exactly as the source's foot
//    does, scaled (C * p * scale): still where the source's stands still, and a rig with
//    the source's own proportions is left as it is. The correction's velocity is the
//    scaled source foot's horizontal velocity minus the target foot's (double support: the
//    mean over the planted feet), and between contacts it fades to 0 over
//    `blend_s` (smoothstep), so the scaled source velocity takes over without a jump in
//    either position or velocity. The shift accumulates: the character travels as its
//    own legs carry it. Vertical motion is untouched.
// With --feet plant the path follows a still foot instead (StrideOptions::hold_still).
// Only translations change: of the children of each top-level node (every node moves
// together, IK feet under a container included), or of a top-level node that takes the
// root translation anyway. A still container stays still: Torque moves the shape's root
// node itself (computeBounds), and a track on it would undo that. No rotation and no bone
// length changes.
//
// "Planted" is the source's contacts (src/contacts.h, the ankle intervals): a frame and
// the next inside one contact, the same frames cfg/foot_measure.h measures the slide on.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "cfg/apply.h"
#include "cfg/cfg.h"
#include "cfg/foot_plant.h"
#include "src/bvh.h"
#include "src/contacts.h"
#include "src/rig.h"

namespace bvhfit {

enum class StrideMode { kScaled, kFeet };
// "feet", "scaled"; false otherwise.
bool ParseStrideMode(const std::string& text, StrideMode* mode);

struct StrideOptions {
  double blend_s = 0.1;  // the correction fades out (and in) over this long outside contacts
  // Follow a still foot instead of the source's (which slides a little itself): for
  // --feet plant, which holds planted feet still anyway, so its leg IK is left only what
  // a translation cannot do (double support, height).
  bool hold_still = false;
};

// The core rule on plain signals. foot_paths_world[leg][frame]: the foot node's world
// position in the uncorrected output; followed_paths_world[leg][frame]: where that foot
// should move while planted (the source's foot, scaled into the target's world); all
// legs the same number of frames. contacts[leg]: that leg's planted intervals (sorted).
// Returns, per frame, the horizontal (perpendicular to unit `up`) world offset to add to
// the whole character; offset[0] = 0.
std::vector<Vec3> StrideOffsets(const std::vector<std::vector<Vec3>>& foot_paths_world,
                                const std::vector<std::vector<Vec3>>& followed_paths_world,
                                const std::vector<std::vector<ContactInterval>>& contacts, const Vec3& up,
                                std::int64_t blend_frames);

struct StridePath {
  std::vector<Vec3> offset_world;  // per source frame, target world units, horizontal
  std::vector<int> shifted;        // the nodes whose translation carries the offset (see above)
  std::vector<int> parents;        // the rig's (Skeleton::parents)
  int legs = 0, contacts = 0;      // what the path was made from, for the summaries
};

// Applies `cfg` with `apply` (its after_frame ignored: the path is made from the output
// before --feet and --root-motion, grounding included) at every frame and measures the
// foot nodes legs[i] (TargetChainOf of contacts.feet[i]; legs without a foot node are left
// out) against the source's ankles (contacts.feet[i].foot) carried by C and the scale.
// `up`: the target's world up. `uncorrected` (optional): that output already made, every
// frame of ApplyCfg(source, target, cfg, apply without after_frame); read instead of
// applied again (a caller that writes the clip applies it anyway). The same path either way.
Status BuildStridePath(const RawBvh& source, const Rig& target, const Cfg& cfg, const ApplyOptions& apply,
                       const SourceContacts& contacts, const std::vector<LegChain>& legs, const Vec3& up,
                       const StrideOptions& options, StridePath* out, const TargetMotion* uncorrected = nullptr);

// On one frame's parent_from_joint (ApplyFrame's output): shifts the `shifted` nodes by
// the frame's world offset (expressed in each one's parent frame).
void ApplyStridePath(const StridePath& path, std::int64_t frame, std::vector<Transform>* target_local);

}  // namespace bvhfit
