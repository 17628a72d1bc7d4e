// Applying a cfg to a BVH motion, bit-for-bit as Torque's importBvh does:
//   local_T(frame) = D_T * P * F * R * F^-1,   R = C * Rbvh(frame) * C^T
// (../shared/docs/cfg-format.md). C is `target_from_source_axes`.
//
// Decisions where the spec leaves room (all documented in the spec's terms):
// - Rotations are 3x3 matrices exactly as Torque builds them (M(a)*M(b), ...); D_T is
//   the target node's rest local rotation from the rig. Target nodes without a line keep
//   their rest local transform. Non-root nodes keep their rest translation.
// - Root translation: Torque REPLACES the root node's translation with C * p_bvh * scale.
//   The node that receives it is the one driven by the "root line": in classic mode the
//   line whose source is BVH joint 0 (p_bvh = joint 0's position channels, i.e. its
//   position in the BVH world); otherwise the line of the mapped source bone that has no
//   mapped source ancestor (p_bvh = that bone's BVH world position, which is the same
//   thing when it is joint 0, and follows a dummy root such as Bandai's joint_Root).
//   C * p_bvh * scale is the node's WORLD position; for a node with ancestors (Armature,
//   Z_UP, an unmapped BVH root) it is expressed in its parent's space at that frame, so
//   the world position is exactly C * p_bvh * scale whatever the ancestors do.
// - Non-classic composition: for the line S -> T, Rbvh is S's rotation relative to the
//   source bone S_p that drives T's nearest mapped TARGET ancestor: G(S_p)^-1 * G(S) (world
//   rotations of this frame); with no mapped target ancestor, G(S) (every source ancestor
//   composed). When the mapping keeps the hierarchy this is the product of the local
//   rotations of S's unmapped ancestors up to S_p, times S's own, R(u1) * ... * R(uk) * R(S);
//   it is also what the solver's closed form assumes when it does not (a detached IK foot
//   under the target's root, driven by LeftFoot below LeftLeg, then turns with the whole
//   body as its source does). `classic` uses R(S) alone, as Torque.
// - Detached nodes (non-classic only): a driven node T whose source bone's nearest
//   mapped ancestor drives a node N that is not an ancestor of T (RobotExpressive's and
//   Wizard's IK feet under the root, driven by LeftFoot below LeftLeg) would keep its
//   rest place while the leg moves. Its translation is set so that it stays where it is
//   at rest relative to N: world(T) = world(N) * rest_world(N)^-1 * rest_world(T).
//   Torque has no such rule; `classic` leaves such nodes at their rest translation.
#pragma once

#include <cstdint>
#include <functional>
#include <limits>
#include <memory>
#include <vector>

#include "cfg/cfg.h"
#include "src/bvh.h"
#include "src/rig.h"

namespace bvhfit {

struct FootGround;  // cfg/foot_ground.h

struct ApplyOptions {
  Mat3 target_from_source_axes = Mat3::Identity();  // C
  double scale = 1.0;          // target length units per source length unit
  // Torque exactly: unmapped source bones between mapped ones are ignored. When false,
  // their rotations are composed into the next mapped descendant.
  bool classic = false;
  // Added to the root line's world position (target units and axes): the floor
  // correction of `--floor source` (tools/app/app.h FloorFromOption). Torque has none.
  Vec3 root_offset = Vec3::Zero();
  // Runs on ApplyFrame's result of every frame (non-classic only): `--feet plant`
  // (cfg/foot_plant.h) and `--root-motion` hook in here, after the rotation retarget.
  std::function<void(std::int64_t frame, std::vector<Transform>* target_local)> after_frame;
  // Set by `--floor source` too: feet whose skinned vertices would go below the rest floor
  // are turned toward flat about the ankle (cfg/foot_ground.h). Not in `classic`.
  std::shared_ptr<const FootGround> feet;
  // Set by `--floor source` too: the height along the target's up where the output's feet
  // stand (the scaled source floor); NaN when unknown (the measure then takes the rest floor).
  double floor_height = std::numeric_limits<double>::quiet_NaN();
};

// The retargeted motion on the target rig: parent_from_joint for every target node and
// frame (row-major: frame * num_nodes + node). Rotations and translations in target units.
struct TargetMotion {
  int num_nodes = 0;
  std::int64_t num_frames = 0;
  double frame_time_s = 0.0;
  std::vector<Transform> local;
  // The node that takes the root translation (RootTranslationNode), or -1 when unknown
  // (a motion made by hand). Detached nodes move too, so this is not "the node that moves".
  int translation_node = -1;
  const Transform* Frame(std::int64_t f) const { return local.data() + f * num_nodes; }
};

// Validates the cfg against both skeletons (indices in range, no target driven twice);
// errors name the cfg line.
Status ValidateCfg(const Cfg& cfg, const RawBvh& source, const Rig& target, const std::string& cfg_name);

// One frame, for streaming writers: parent_from_joint of every target node.
void ApplyFrame(const RawBvh& source, const Rig& target, const Cfg& cfg, const ApplyOptions& options,
                std::int64_t frame, std::vector<Transform>* target_local);

// The target node whose translation ApplyFrame sets (the root line's target), or -1
// when no line is the root line. Every other node keeps its rest translation.
int RootTranslationNode(const RawBvh& source, const Cfg& cfg, const ApplyOptions& options);

// What ApplyFrame works out from the cfg and the two skeletons before it looks at a
// frame, computed once (MakeApplyPlan) so that a clip's frames cost only their own
// arithmetic: which line is the root line and the chains its translation goes through,
// each line's constant factors (D_T * P * F and F^T), the source bone each line's
// rotation is taken relative to (non-classic), the detached nodes with their anchors and
// rest offsets, and which source joints any of that reads. ApplyPlannedFrame gives the
// same numbers as ApplyFrame bit for bit (the same operations in the same order); the
// plan refers to nothing, so it stays valid while the source's frame values change, but
// not when its hierarchy, the rig or the cfg does.
struct ApplyPlan {
  struct Line {
    int source = -1, target = -1;
    int anchor_source = -1;  // non-classic: the source bone driving T's nearest mapped target ancestor
    Mat3 rest_pose_fix = Mat3::Identity();  // D_T * P * F
    Mat3 fix_transposed = Mat3::Identity();  // F^-1 = F^T
  };
  struct Detached {  // apply.h "Detached nodes": world(T) = world(anchor) * offset
    int target = -1, anchor = -1;
    Vec3 offset_in_anchor = Vec3::Zero();  // rest_world(anchor)^-1 * rest_world(T).translation
    int parent = kNoParent;  // the target's parent
    std::vector<int> anchor_ancestors, parent_ancestors;  // nearest first
  };
  bool classic = false;
  Mat3 target_from_source_axes = Mat3::Identity();
  double scale = 1.0;
  Vec3 root_offset = Vec3::Zero();
  std::vector<Transform> target_rest_local;
  std::vector<Line> lines;
  int root_line = -1;  // index into `lines`, or -1
  std::vector<int> root_source_ancestors;  // non-classic: ancestors of the root line's source, nearest first
  std::vector<int> root_target_ancestors;  // ancestors of the root line's target, nearest first
  std::vector<Detached> detached;
  std::vector<bool> source_needed;  // source joints whose local transform some step reads
  int translation_node = -1;  // RootTranslationNode
  // Non-classic only: the options' grounding (on `*skeleton`, the target's, which must
  // outlive the plan) and after_frame, in that order after the rotations and detached nodes.
  std::shared_ptr<const FootGround> feet;
  const Skeleton* skeleton = nullptr;
  std::function<void(std::int64_t frame, std::vector<Transform>* target_local)> after_frame;
};

// Per-frame workspace of ApplyPlannedFrame; reused across frames, so the loop allocates
// only on its first frame.
struct ApplyScratch {
  std::vector<Transform> source_local;
  std::vector<Quat> source_world_rotation;
  std::vector<Transform> after_frame_local;
};

// The plan of (source hierarchy, target, cfg, options). The cfg must be valid for both
// (ValidateCfg); callers that have not checked it call ValidateCfg first.
ApplyPlan MakeApplyPlan(const RawBvh& source, const Rig& target, const Cfg& cfg, const ApplyOptions& options);

// ApplyFrame through a plan: parent_from_joint of every target node into
// target_local[0 .. target nodes), the same numbers as ApplyFrame.
void ApplyPlannedFrame(const ApplyPlan& plan, const RawBvh& source, std::int64_t frame, ApplyScratch* scratch,
                       Transform* target_local);

// Validates (errors name the cfg "cfg"; callers that know the file call ValidateCfg
// first), then fills every frame.
Status ApplyCfg(const RawBvh& source, const Rig& target, const Cfg& cfg, const ApplyOptions& options,
                TargetMotion* out);

}  // namespace bvhfit
