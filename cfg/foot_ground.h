// Feet that would go through the floor (issue 13, `--floor source`, composed apply only).
//
// A target foot turns as its source foot turns (aimed at the toes, or keeping its rest
// relation when it is a leaf such as RobotExpressive's IK feet). When the target's foot is
// longer for its leg than the source's (the robot's boots are about half a leg long, a
// mocap foot a quarter), the same toe-down pitch at the same ankle height puts the target's
// toes far below the floor while the source's toes touch it (Bandai walk -> RobotExpressive:
// ankle 0.18 leg lengths up, foot pitched 68 deg, toes 0.45 leg lengths under the floor).
// The fix is the one a foot-contact solver makes: per frame, a foot whose own skinned
// vertices go below the floor the output stands on (less an allowance) is turned about its ankle toward
// flat (its rest orientation turned about the up axis to the current heading) by the
// smallest amount that brings them back up; its children turn with it. The ankle, the leg
// and every other node stay as they are, so segment directions down to the ankle and the
// root motion are untouched. Torque has no such rule: `classic` never grounds feet.
#pragma once

#include <memory>
#include <vector>

#include "src/conventions.h"
#include "src/skeleton.h"
#include "src/skinned_mesh.h"

namespace bvhfit {

struct GroundedFoot {
  int node = -1;                // the foot node (target index)
  std::vector<int> subtree;     // node and its descendants, parents first
  std::vector<int> vertices;    // mesh vertices whose heaviest joint is in `subtree`
  LowestVertexSearch search;    // over `vertices` (src/skinned_mesh.h)
};

struct FootGround {
  std::shared_ptr<const SkinnedMesh> mesh;
  Vec3 up = Vec3::UnitY();        // target world up
  double lowest_allowed = 0.0;    // height along `up` a foot's vertices may reach
  std::vector<Transform> rest_world;
  std::vector<GroundedFoot> feet;
};

// The feet to ground: `foot_nodes` (the targets of the toes and feet roles, in the order they
// are turned: toes before their foot), each with the vertices weighted most to it or below
// it. `floor` is the height the feet stand on (ApplyOptions::floor_height), `allowance` how
// far below it a foot may go before it is turned (target units). Feet without vertices are
// dropped; returns null when none is left.
std::shared_ptr<const FootGround> PrepareFootGround(const Skeleton& skeleton, std::shared_ptr<const SkinnedMesh> mesh,
                                                    const Vec3& up, double floor, double allowance,
                                                    const std::vector<int>& foot_nodes);

// Grounds the feet of one frame of parent_from_joint locals (see above).
void GroundFeet(const FootGround& ground, const Skeleton& skeleton, std::vector<Transform>* local);

}  // namespace bvhfit
