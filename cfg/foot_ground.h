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
//
// Turning feet is not enough when the body itself stands lower for its legs than the
// source's: the root height is corrected once, from the two rest poses (FloorFromOption),
// which holds only while the legs have their rest shape. Knees bent in a clip's stance or a
// kneel put a target whose thigh, shin and foot proportions differ from the source's (or
// whose knee and shin have skin below the joints the source's floor is judged by) under
// the floor while the source's knee or toes touch it (assimp's boxing kneel -> girl: 0.30
// leg lengths). So after the feet are turned, a frame whose lowest leg vertex is still
// below the allowed height lifts the whole body straight up by the shortfall (the nodes
// the root path moves, so detached IK feet come along). A frame that is above it is left
// exactly as it is: airborne frames stay airborne, standing ones keep their heights.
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
  double floor = 0.0;             // height along `up` of the floor the feet are kept on
  double lowest_allowed = 0.0;    // height along `up` a foot's vertices may reach
  std::vector<Transform> rest_world;
  std::vector<GroundedFoot> feet;
  // The body lift (see above): the nodes that carry it (top-level moving nodes, as the root
  // path's) and the search over the legs' vertices; no lift when `lifted` is empty.
  std::vector<int> lifted;
  std::vector<int> parents;             // the skeleton's, for the lifted nodes' frames
  std::vector<int> leg_vertices;        // weighted most to a leg node or one below it
  LowestVertexSearch legs;              // over `leg_vertices`
  // The nodes whose world transforms the grounding reads (the searches' joints, the feet,
  // their parents and subtrees) with their ancestors, in index order (parents first): a
  // frame poses only these, not the arms and fingers. Empty: pose every node.
  std::vector<int> posed;
};

// The feet to ground: `foot_nodes` (the targets of the toes and feet roles, in the order they
// are turned: toes before their foot), each with the vertices weighted most to it or below
// it. `floor` is the height the feet stand on (ApplyOptions::floor_height), `allowance` how
// far below it a foot may go before it is turned (target units). Feet without vertices are
// dropped. `leg_nodes` (the targets of the thigh, shin, foot and toes roles) and
// `translation_node` (the root line's target, ApplyFrame's RootTranslationNode) set up the
// body lift: the vertices weighted most to a leg node or below it; no lift when there are
// none or translation_node is -1. Returns null when neither a foot nor the lift is left.
std::shared_ptr<const FootGround> PrepareFootGround(const Skeleton& skeleton, std::shared_ptr<const SkinnedMesh> mesh,
                                                    const Vec3& up, double floor, double allowance,
                                                    const std::vector<int>& foot_nodes,
                                                    const std::vector<int>& leg_nodes = {}, int translation_node = -1);

// The nodes a world-space move of the whole body goes through: the translation node when
// it is top-level, else every child of a top-level node that is not itself moving (the
// container's children: the hips and detached IK nodes). Their parents are top-level, so
// their parents' local rotations are their world rotations.
std::vector<int> BodyMoveNodes(const Skeleton& skeleton, int translation_node);

// The floor a `--floor source` output's feet are kept on and its floor figure is judged
// against (cfg/bone_measure.h), target units along up: the rest floor (the lowest skinned
// vertex at rest, what a viewer loading the rig shows as its ground: three.js's check judges
// against it), unless the ground the output was placed on (`placed`, ApplyOptions::
// floor_height) lies more than half a leg from it: then the rest pose does not stand on the
// ground (raylib's girl: a bind pose floating a whole leg above its node pose) and the lower
// of the two is taken. `placed` NaN: the rest floor. Judged against a scaled source ground
// that lies below the rest floor, legs standing that far under the floor a viewer shows
// would read as standing on it; above it (Daz 02_02, Biovision 10_01: 0.08 leg lengths),
// feet on the rest floor read as sunk.
double KeptFloorHeight(double placed, double rest_floor, double leg);

// Grounds the feet of one frame of parent_from_joint locals, then lifts the body when its
// legs are still below the allowed height (see above). `lift_out` (optional): the lift
// applied along `up`, target units (0 when none).
void GroundFeet(const FootGround& ground, const Skeleton& skeleton, std::vector<Transform>* local,
                double* lift_out = nullptr);

}  // namespace bvhfit
