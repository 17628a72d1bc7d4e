// The one measure of a retarget (issue 13): for every mapped target bone, its direction in
// world space against the direction of the source bone that drives it, in degrees, in the
// target's axes. The fit (solver/) aligns exactly what this measures.
//
// What "a bone's direction" is, per mapped pair (S -> T), decided once from the rest (target)
// and reference (source) poses:
//  - Body frame (branching nodes: hips, chest). T is the lowest mapped node above a mapped
//    Left*/Right* pair of the same role (both hips, both shoulders). Its frame: x from the
//    right to the left joint of that pair, y toward the spine's top (the first mapped of
//    Neck, Head, UpperChest, Chest, Spine below it) made perpendicular to x, z = x cross y.
//    This does not depend on proportions (how far the hip joints sit below the pelvis
//    node), unlike directions to each child. The frame is fixed to the bone: per frame it
//    is world_rotation(bone) * bone_from_frame, on both sides.
//  - Segment (every other bone): head = the joint, tail =
//      1. the one mapped bone below it in the SOURCE tree (thigh -> shin, shin -> foot even
//         when the target's foot is a detached IK node under the root: its world position
//         is what a viewer sees), unless the source reaches it through an unmapped joint
//         that branches while the target has a child off the path to it (forearm -> hand
//         -> thumb against a robot's palms beside its thumb): then case 3. Unmapped joints
//         between that turn in the clip (CMU's Neck1 between Neck and Head, MHX's spine03)
//         do not change the pairing: a viewer sees Neck -> Head on both sides. Composed
//         apply gives their turn to the child, so no fixed rotation of S follows that
//         segment exactly when they turn away from the reference pose (MakeHuman's
//         one-frame benchmark poses bend every spine and twist joint): the fit aims at
//         its mean direction over the clip (source_tail_through_unmapped);
//      2. several such mapped bones: the mean of their positions, on each side;
//      3. otherwise each side on its own: the source's next joint along a single-child
//         chain, else the mean of its children, else its End Sites; the target's only child,
//         else the child along its bone axis (see below), else the mean of its children,
//         else its End Sites, else its local bone axis.
//    The bone axis is the local axis most single-child bones point along at their child
//    (LocalBoneAxis: +Y on Blender's glTF exports); on a rig without one, a leaf without a
//    child or End Site is not measured, and says so.
// The hips rotation change: per frame, the angle between the target hips' world rotation
// change since the first frame and the source hips' (a flip shows as ~180).
#pragma once

#include <cstdint>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "cfg/apply.h"
#include "cfg/cfg.h"
#include "cfg/foot_measure.h"
#include "src/bvh.h"
#include "src/conventions.h"
#include "src/bvh_frames.h"
#include "src/rig.h"
#include "src/skeleton.h"

namespace bvhfit {

struct SkinnedMesh;  // src/skinned_mesh.h

// One mapped pair the measure judges (role from heuristics/mapping.h; may be empty).
struct MeasuredPair {
  int source = -1, target = -1;
  std::string role;
};

// A point fixed to a joint: world_from_joint * local (local in the joint's own frame; for
// the source in the source's axes).
struct JointPoint {
  int joint = -1;
  Vec3 local = Vec3::Zero();
};

enum class BoneMeasureKind { kSegment, kBodyFrame, kNotMeasured };

struct BoneMeasureSpec {
  int source = -1, target = -1;
  std::string role;
  BoneMeasureKind kind = BoneMeasureKind::kNotMeasured;
  std::string how;  // what the tail or frame is, or why the bone is not measured
  // kSegment.
  JointPoint target_tail, source_tail;
  // kBodyFrame: the frame in the bone's own frame (source: source axes).
  Quat target_bone_from_frame = Quat::Identity(), source_bone_from_frame = Quat::Identity();
  // The same quantities where the fit aligns them: the target at rest, the source in its
  // reference pose (target axes). Unit directions; frames as rotations (columns x, y, z).
  Vec3 target_rest_dir = Vec3::Zero(), source_reference_dir = Vec3::Zero();
  Quat target_rest_frame = Quat::Identity(), source_reference_frame = Quat::Identity();
  // Case 2 of a segment (several mapped bones below): the directions to each, which fix
  // the twist the mean direction leaves free. Same frames as the *_dir above.
  std::vector<Vec3> target_rest_child_dirs, source_reference_child_dirs;
  // A segment whose source tail (a mapped joint) is reached through unmapped joints: when
  // they turn, its direction in S's frame changes from frame to frame.
  bool source_tail_through_unmapped = false;
};

struct BoneMeasureInput {
  const Skeleton* source = nullptr;  // BvhSkeleton(source)
  const Skeleton* target = nullptr;
  std::vector<Transform> source_reference_world;  // world_from_joint, source axes
  std::vector<Transform> target_rest_world;       // world_from_node, target axes
  Mat3 target_from_source_axes = Mat3::Identity();  // C
  std::vector<MeasuredPair> pairs;
  // Per source joint: does its local rotation change over the clip (SourceJointsThatTurn)?
  // Empty: none does. Only said in `how`.
  std::vector<bool> source_turns;
};

// Per joint of the BVH: whether its local rotation differs (by more than 0.01 deg) from
// frame 0 at any of up to 2000 evenly spaced frames. `frames` (optional): the clip's
// MakeBvhLocalFrames (src/bvh_frames.h), read instead of its channels (the same answer).
std::vector<bool> SourceJointsThatTurn(const RawBvh& source, const BvhLocalFrames* frames = nullptr);

// One spec per pair, in the order of input.pairs. Pairs out of range are kNotMeasured.
std::vector<BoneMeasureSpec> BuildBoneMeasures(const BoneMeasureInput& input);

// The rig's bone axis: the local axis (+-X, +-Y, +-Z) that points at the child (within
// 5 deg) of at least 80% of the bones with exactly one child (at least 3 of them); zero
// when no axis does. Blender's glTF export gives +Y; other exporters their own axis.
Vec3 LocalBoneAxis(const Skeleton& skeleton, const std::vector<Transform>& rest_world);
// LocalBoneAxis(...) == +Y (Blender's glTF convention).
bool BonesAlongLocalY(const Skeleton& skeleton, const std::vector<Transform>& rest_world);

// Degrees per spec for one frame; NaN for kNotMeasured and for a segment that has no
// length in this frame on either side. world_from_joint of every joint.
void BoneErrorsDeg(const std::vector<BoneMeasureSpec>& specs, const Mat3& target_from_source_axes,
                   const std::vector<Transform>& source_world, const std::vector<Transform>& target_world,
                   std::vector<double>* errors_deg);

// The spec whose role is "Hips", else -1.
int HipsSpecIndex(const std::vector<BoneMeasureSpec>& specs);

// Angle (degrees) between the hips' world rotation change from `first` to `now` on the
// target and on the source (source rotations taken into target axes).
double HipsChangeDeg(const BoneMeasureSpec& hips, const Mat3& target_from_source_axes,
                     const std::vector<Transform>& source_first, const std::vector<Transform>& target_first,
                     const std::vector<Transform>& source_now, const std::vector<Transform>& target_now);

// Over frames: per bone and overall. Values in degrees; NaN where nothing was measured.
struct BoneMeasureStats {
  struct Bone {
    double mean_deg = std::numeric_limits<double>::quiet_NaN();
    double max_deg = std::numeric_limits<double>::quiet_NaN();
    std::int64_t worst_frame = -1;
    std::int64_t frames = 0;  // frames where it was measured
  };
  std::vector<BoneMeasureSpec> specs;
  std::vector<Bone> bones;  // one per spec
  std::int64_t frames = 0;
  double mean_deg = std::numeric_limits<double>::quiet_NaN();  // over every bone and frame
  double p95_deg = std::numeric_limits<double>::quiet_NaN();
  double max_deg = std::numeric_limits<double>::quiet_NaN();
  std::string worst_bone;
  // Hips rotation change against the source's; NaN when no pair has the Hips role.
  double hips_change_max_deg = std::numeric_limits<double>::quiet_NaN();
  std::int64_t hips_change_frames_over_5 = 0;
  // Planted-foot slide and floor penetration per foot (cfg/foot_measure.h, every frame
  // up to 500 samples, whatever `step`); empty when not measured (listed below).
  std::vector<FootMeasure> feet;
  // The floor (issue 13): per measured frame the lowest LEG vertex of the target's skinned
  // mesh (linear blend skinning, src/skinned_mesh.h; vertices weighted most to a node a leg
  // role maps or one below it, IK feet included) along the target's up, minus the floor:
  // where `--floor source` stands the output (ApplyOptions::floor_height), else the rest
  // floor (the lowest vertex of the skinned rest pose), in target leg lengths (the Hips
  // node's rest height above that floor); negative = below the floor. NaN when it cannot
  // be computed; floor_how then says why ("no skin", ...), else what was measured.
  double floor_min_leg = std::numeric_limits<double>::quiet_NaN();
  double floor_mean_leg = std::numeric_limits<double>::quiet_NaN();
  std::int64_t floor_worst_frame = -1;
  std::string floor_worst_joint;  // the joint weighted most on the lowest vertex at that frame
  std::string floor_how;
  // The same over every vertex (what tests/js/three_check.mjs's floor.min_leg measures):
  // long arms reach below the floor where the legs do not.
  double floor_any_min_leg = std::numeric_limits<double>::quiet_NaN();
  std::string floor_any_worst_joint;
  // The source's own figure at the same frames: the lowest joint or End Site of the source
  // Hips' subtree against the floor it usually stands on (the median of those per-frame
  // lowest points: its zero pose need not stand), in source leg lengths (the median Hips
  // height above that frame's lowest point). Feet that go below their own floor in the
  // clip show here; NaN without a Hips pair.
  double source_floor_min_leg = std::numeric_limits<double>::quiet_NaN();
  // Listed, never shown as 0: bones without a tail, and the measures that could not be
  // computed for this pair, with the reason.
  std::vector<std::string> not_measured;
};

// Applies `cfg` at every `step`-th frame (step >= 1) and measures. The source's reference
// pose is its zero pose when reference_frame < 0. `target_mesh` (optional): LoadSkinnedMesh
// of this same target, already made by the caller (retarget reads it once, with the rig, for
// the floor and the measure); null: the measure loads it. The results are the same.
Status MeasureRetarget(const RawBvh& source, const Rig& target, const Cfg& cfg, const ApplyOptions& apply,
                       const std::vector<MeasuredPair>& pairs, std::int64_t reference_frame, std::int64_t step,
                       BoneMeasureStats* out, const std::shared_ptr<const SkinnedMesh>& target_mesh = nullptr);

// The MeasureRetarget above in two steps (issue 16), for a caller that has the source, the
// target and C before the other apply options are chosen (retarget prepares on its second
// core while the floor, feet and stride are chosen on the first): PrepareMeasure does what
// needs no ApplyOptions but C (the specs, which source joints turn, the source's world pose
// at every measured frame, the target's mesh and vertex searches, the source's foot contacts
// and foot paths: PrepareFeetOfPairs); the MeasureRetarget below
// does the rest. The two in a row are the MeasureRetarget above, which is made of them.
struct PreparedMeasure;
std::shared_ptr<const PreparedMeasure> PrepareMeasure(const RawBvh& source, const Rig& target,
                                                      const Mat3& target_from_source_axes,
                                                      const std::vector<MeasuredPair>& pairs,
                                                      std::int64_t reference_frame, std::int64_t step,
                                                      const std::shared_ptr<const SkinnedMesh>& target_mesh = nullptr,
                                                      const BvhLocalFrames* frames = nullptr);
// `prepared` must be PrepareMeasure's for this source and target, with the C of `apply` (else
// an error). `frames` above (optional): MakeBvhLocalFrames(source), read instead of its
// channels. `written` (optional): every frame of ApplyCfg(source, target, cfg, apply), its
// hooks included, as the writer has them: read instead of applying the measured frames
// again. The results are the same either way.
Status MeasureRetarget(const RawBvh& source, const Rig& target, const Cfg& cfg, const ApplyOptions& apply,
                       const PreparedMeasure& prepared, BoneMeasureStats* out,
                       const TargetMotion* written = nullptr);

// "mean 1.23, p95 4.56, max 7.89 deg over N bones x M frames; hips change max X deg".
// The floor has its own line (FormatFloorLine).
std::string FormatMeasureLine(const BoneMeasureStats& stats);
// "lowest vertex -0.031 leg lengths vs the rest floor (frame F, LeftFoot); source's feet
// -0.012" or "lowest vertex: not measured: no skin".
std::string FormatFloorLine(const BoneMeasureStats& stats);

}  // namespace bvhfit
