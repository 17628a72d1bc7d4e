// `--root-motion keep|in-place|extract` (issue 20), applied per frame after the rotation
// retarget (and after `--feet plant`, so planted feet stay planted relative to the body):
//  - keep: the motion as the BVH moves the hips (Torque's; the default).
// "The hips" are the rig's pelvis (src/rig_measure.h FindPelvis).
//  - in-place: the hips' horizontal displacement from their rest place is removed, for
//    engines that move the character by code. Every top-level node is shifted by it, so
//    the whole character moves together (IK feet and poles under a container included);
//    heights are kept.
//  - extract: a root bone at the floor carries the horizontal motion and the facing yaw;
//    the hips carry the rest (world poses below the root bone are unchanged). The root
//    bone is the highest ancestor of the hips that the output writes as a bone (a glTF
//    skin joint; for a BVH rig its own root) and stands at the floor at rest (within
//    0.1 leg lengths of the rest floor). BVH output of a glTF rig is rooted at the hips
//    (tools/app/output.h), so it has no such bone; that, and a rig without one, is an
//    error naming what was expected.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "cfg/apply.h"
#include "cfg/cfg.h"
#include "src/bvh.h"
#include "src/rig.h"

namespace bvhfit {

enum class RootMotionMode { kKeep, kInPlace, kExtract };
// "keep", "in-place", "extract"; false otherwise.
bool ParseRootMotionMode(const std::string& text, RootMotionMode* mode);

struct RootMotion {
  RootMotionMode mode = RootMotionMode::kKeep;
  int hips = -1;                 // the pelvis (src/rig_measure.h FindPelvis)
  int root_bone = -1;            // extract: the bone that carries the motion
  Vec3 up = Vec3::UnitY();       // target world up, unit
  Transform hips_rest_world, root_bone_rest_world;
  Vec3 forward_rest = Vec3::UnitZ();  // horizontal, the hips' facing at rest (extract's yaw 0)
  std::vector<int> top_level;    // nodes without a parent (in-place shifts them)
  std::string note;              // what was chosen, for the summaries
};

Status PlanRootMotion(RootMotionMode mode, const RawBvh& source, const Rig& target, const Cfg& cfg,
                      const ApplyOptions& apply, bool bvh_output, RootMotion* out);

// On one frame's parent_from_joint (after ApplyFrame and any foot plant).
void ApplyRootMotion(const RootMotion& plan, const Skeleton& rig, std::int64_t frame,
                     std::vector<Transform>* target_local);

}  // namespace bvhfit
