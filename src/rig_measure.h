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
// Y-up, Torque's TorqueZUpFromYUp() when it is Z-up (only those two, as `y|z` offers).
Mat3 GuessTargetFromSourceAxes(const Rig& target, std::string* reason = nullptr);

// Leg length in the skeleton's units: the larger of (a) pelvis -> hip -> knee -> ankle
// along the longest leg (first three non-zero segments) and (b) the pelvis height above
// the lowest joint or End Site along `up`. (b) covers rigs whose feet are IK helpers
// outside the leg chain; (a) covers zero poses that do not stand. 0 when unknown.
double EstimateLegLength(const Skeleton& skeleton, const Vec3& up);

}  // namespace bvhfit
