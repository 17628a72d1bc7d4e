// Rough measurements of a humanoid rest skeleton, for the `auto` choices of up axis and
// scale. Topology only (no names): the pelvis is the first joint, in depth-first order,
// with at least two children that have children of their own (spine + legs, or, as in
// MHX rigs, spine + a Hips joint carrying both legs); its largest child subtree is the
// upper body, the other deep children are the legs. IK helpers and sockets are leaves
// and do not count.
#pragma once

#include <string>
#include <vector>

#include "src/rig.h"
#include "src/skeleton.h"

namespace bvhfit {

// The pelvis as above; when no joint qualifies, the first joint with three or more
// children, else joint 0.
int FindPelvis(const Skeleton& skeleton);

// Where the pelvis, the upper body and the legs are when something better than the
// topology rule above found them (the mapping's roles, heuristics/mapping.h
// BodyPartsOf), so that map, solve and retarget measure the body they map. Subtree
// roots; pelvis -1 means "not known": the functions below then use FindPelvis.
struct BodyParts {
  int pelvis = -1;
  int upper = -1;
  std::vector<int> legs;
};
Vec3 GuessUpAxis(const Skeleton& skeleton, const BodyParts& parts, std::string* reason = nullptr);
Mat3 GuessTargetFromSourceAxes(const Rig& target, const BodyParts& parts, std::string* reason = nullptr);
double EstimateLegLength(const Skeleton& skeleton, const BodyParts& parts, const Vec3& up);

// The principal axis (+-X, +-Y or +-Z) nearest to "up" in the rest pose: from the centroid
// of the legs' joints to the centroid of the upper body's joints (head above hips).
// `reason` (optional) says what was measured.
Vec3 GuessUpAxis(const Skeleton& skeleton, std::string* reason = nullptr);

// `--target-up auto`: C for a Y-up BVH source onto this rig. Identity when the rig is
// Y-up. A Z-up BVH rig (MakeHuman, MHX) gets the inverse of YUpFromZUp(), the turn bvhfit
// reads a Z-up BVH source with (--source-up) and three.js/Blender view one with (-90 about
// X): +Z forward -> -Y. With Torque's C there, a clip walking +Z was seen walking -Z, and a
// round trip through such a target came home turned 180 about up. Every other Z-up rig (a
// Torque shape, an Assimp file) gets Torque's TorqueZUpFromYUp() (only those, as `y|z` offers).
Mat3 GuessTargetFromSourceAxes(const Rig& target, std::string* reason = nullptr);
// C for a rig known to be Z-up (`--target-up z`): the same choice auto makes for a Z-up
// rig, so naming the axis never turns a Z-up BVH target 180 deg against auto's result.
Mat3 ZUpTargetFromSourceAxes(const Rig& target);

// Leg length in the skeleton's units: the larger of (a) pelvis -> hip -> knee -> ankle
// along the longest leg (first three non-zero segments) and (b) the pelvis height above
// the lowest joint or End Site along `up`. (b) covers rigs whose feet are IK helpers
// outside the leg chain; (a) covers zero poses that do not stand. 0 when unknown.
double EstimateLegLength(const Skeleton& skeleton, const Vec3& up);

}  // namespace bvhfit

namespace bvhfit {

// The rig's floor at rest: the lowest height along `up` (rig world units) of what stands
// on the ground. glTF rigs with a mesh skinned by the rig's skin: its lowest vertex (every
// POSITION of every primitive of the nodes using that skin), placed in the bind space the
// loader uses for the rest pose (the world of the top-most skin joint's parent; with
// `--rest node` too, where node and bind pose may differ). Quantized or sparse POSITION
// accessors count with the corners of their min/max box. Otherwise (BVH rigs, no skinned
// mesh) the lowest joint or End Site. `what` says which was used.
double RestFloorHeight(const Rig& rig, const Vec3& up, std::string* what = nullptr);

// The lowest joint or End Site along `up` of world poses `world` of `skeleton`.
double LowestJointHeight(const Skeleton& skeleton, const std::vector<Transform>& world, const Vec3& up);

}  // namespace bvhfit

namespace bvhfit {

// Where leaf `joint` ends at rest, as a world position (its bone's real length), for End
// Sites and tails: the file's End Site (BVH rigs); else a node that is neither in the
// joint's subtree nor an ancestor and sits ahead of the joint along the bone axis, within
// 25 degrees and 0.2..2 parent lengths (a detached IK foot or hand node at the bone's end,
// RobotExpressive's Foot.L after LowerLeg.L); else the bone axis with the parent's segment
// length (a neighbour), else the rig's median segment length. The bone axis is the
// joint's local +Y (the glTF/Blender bone convention) when the parent's +Y points at the
// joint (the rig follows that convention), else the parent -> joint direction. `how`
// (optional) names the rule. Returns the joint's own position when nothing gives a length.
Vec3 LeafBoneTail(const Skeleton& skeleton, const std::vector<Transform>& rest_world, int joint,
                  std::string* how = nullptr);

// The median non-zero parent -> joint distance of `world`; 0 when there is none.
double MedianSegmentLength(const Skeleton& skeleton, const std::vector<Transform>& world);

}  // namespace bvhfit
