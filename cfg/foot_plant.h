// `--feet plant` (issue 20): after the rotation retarget (cfg/apply.h), a two-bone IK on
// each target leg holds every planted foot at one world position for the whole contact.
// Never part of the cfg and never in --classic: Torque's importer knows nothing of it.
//
// Two passes, so the streamed writers stay streamed (tools/app/output.h):
//  1. BuildFootPlan: the source's contacts (src/contacts.h) give, per leg, intervals of
//     frames; each gets one world position, the mean of the retargeted foot node over the
//     contact (sampled), raised to the floor plus the foot's rest clearance when below it
//     (never lowered: floating feet are --floor's business, and reaching down would bend
//     the legs away from the source's). How far it was raised is kept per contact.
//  2. ApplyFootPlan, per frame after ApplyFrame: first the whole body is lifted by the
//     raise of the contacts (PlantLift): a retarget whose feet stand below the floor (a
//     root line on a floor-level root whose hips hang lower than the source's) gets its
//     hips lifted, not its knees bent, so the legs keep the source's directions. Then the
//     foot's goal is that position inside
//     the contact, the retargeted position outside, blended over `blend_s` before and
//     after (smoothstep); a foot below the floor is lifted to it at any frame. When a goal
//     is out of the leg's reach the hips drop (along up) just enough; then each leg's
//     thigh and shin turn (SolveTwoBoneIk) so the foot node lands on its goal, and the foot
//     keeps its retargeted world rotation (toes stay as the source put them).
// Bone lengths never change: only rotations of thigh, shin and foot and the hips'
// translation are touched; a foot node that is not below the shin (an IK foot under the
// root) is moved rigidly with the shin, as cfg/apply.h places such nodes.
//
// `--feet follow` (the default, issue 13) is the same IK with another goal (PlantGoal::
// kFollow): during a contact the foot moves horizontally exactly as the source's foot
// does (C * p * scale), from an anchor chosen so the correction is as small as it can be
// (the mean over the contact of where the foot already is, less the source's path); its
// height stays the output's, nothing is lifted or clamped to the floor. Why: the root
// path (cfg/root_path.h) cancels only the mean of two planted feet; a pelvis that turns
// in double support on hips wider than the scaled source's moves the two feet apart and
// together, which the pelvis (a little) and the legs undo. A rig with the source's
// proportions already follows, so the correction there is ~0 and below `min_correction`
// nothing is touched.
// Before the legs, the pelvis the legs hang from turns about up (FootPlan::pelvis, at most
// FootPlan::pelvis_turn_budget_rad): the hip joints swing toward where the planted feet
// must go, every segment keeps its world direction, and what the turn did the legs need
// not (issue 13 allows the hips' rotation change 5 deg from the source's). Then the legs,
// within a direction budget (FootPlan::direction_budget_rad): the correction of a leg is
// scaled down (along itself, continuously) until neither thigh nor shin turns more than
// the budget away from the direction the rotations gave it, so a clip far from what the
// budgets were chosen on slides rather than bends the legs without a bound. Plant (a
// request to hold the feet) has neither: it holds them.
#pragma once

#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "cfg/apply.h"
#include "cfg/cfg.h"
#include "src/bvh.h"
#include "src/contacts.h"
#include "src/rig.h"

namespace bvhfit {

// A leg as joint indices of one skeleton (source joints or target nodes); -1 = none.
struct LegChain {
  std::string name;  // "left", "right"
  int upper = -1, lower = -1, foot = -1, toe = -1;
  bool complete() const { return upper >= 0 && lower >= 0 && foot >= 0; }
};

// The target nodes the cfg's lines drive from a source chain (-1 where no line).
LegChain TargetChainOf(const LegChain& source_chain, const Cfg& cfg);

// World-space rotations that move a two-bone chain so its end reaches `target`:
// thigh_delta turns about `hip` (thigh and everything below), shin_delta then turns about
// the new knee. The knee stays in the chain's plane, on its side: the plane is swung
// with the chain, and the knee bends toward where it was. A (nearly, < 0.5 deg) straight
// chain has no plane: `straight_normal` (the character's left for a knee that bends
// forward) gives it. Unreachable targets: the chain points at them, fully stretched or
// folded. Lengths |knee - hip| and |ankle - knee| are kept exactly.
struct TwoBoneIkResult {
  Quat thigh_delta = Quat::Identity(), shin_delta = Quat::Identity();
  Vec3 knee = Vec3::Zero(), ankle = Vec3::Zero();  // the new positions
  bool reached = false;
};
TwoBoneIkResult SolveTwoBoneIk(const Vec3& hip, const Vec3& knee, const Vec3& ankle, const Vec3& target,
                               const Vec3& straight_normal);

// What a foot's goal is over a contact: held at one place (plant) or moving as the
// source's foot moves (follow).
enum class PlantGoal { kHold, kFollow };

// Follow's budgets, degrees: how far the IK may turn a thigh or shin from the direction
// the rotations gave it, and how far the pelvis may turn about up. Chosen on the 25 real
// pairs with three.js measuring; the values and the figures behind them are at their
// definitions in cfg/foot_plant.cpp (kept out of this header, which most of the code
// includes).
extern const double kFollowDirectionBudgetDeg;
extern const double kFollowPelvisTurnBudgetDeg;

struct FootPlantOptions {
  PlantGoal goal = PlantGoal::kHold;
  double blend_s = 0.15;          // ramp in and out of a contact
  double reach_fraction = 0.999;  // of thigh + shin: the hips drop before the leg locks
  int samples_per_contact = 9;    // frames averaged for a contact's position
  // kFollow only: how far (degrees) the IK may turn a thigh or shin away from the
  // rotations' direction; kHold is never limited.
  double direction_budget_deg = kFollowDirectionBudgetDeg;
  // kFollow only: how far (degrees) the pelvis may turn about up (FootPlan::pelvis); 0 = never.
  double pelvis_turn_budget_deg = kFollowPelvisTurnBudgetDeg;
};

struct PlantedLeg {
  LegChain chain;  // target nodes
  std::vector<ContactInterval> contacts;
  std::vector<Vec3> plant_world;  // one per contact, target world (kFollow: the horizontal anchor of followed_world)
  std::vector<double> raise;      // one per contact: how far plant_world was raised to the floor, >= 0 (may be empty)
  double clearance = 0.0;         // rest height of the foot node above the rest floor, target units
  // kFollow only. Per source frame: the source's ankle carried into the target's world
  // (C * p * scale), so inside contact k the foot's horizontal goal is plant_world[k] +
  // followed_world[frame]. Per contact: that goal less the output's foot at its first and
  // last frame (horizontal), the correction blended in before and out after it.
  std::vector<Vec3> followed_world;
  std::vector<Vec3> start_correction, end_correction;
};

struct FootPlan {
  std::vector<PlantedLeg> legs;
  int hips = -1;               // the node whose translation carries the root (may drop)
  Vec3 up = Vec3::UnitY();     // target world up, unit
  double floor_height = 0.0;   // target world, along up
  std::int64_t blend_frames = 1;
  double reach_fraction = 0.999;
  PlantGoal goal = PlantGoal::kHold;
  double min_correction = 0.0;  // target units: a leg whose goal is closer than this is left as it is
  // kFollow: the most (radians) a thigh or shin turns from the rotations' direction; infinity = unlimited.
  double direction_budget_rad = std::numeric_limits<double>::infinity();
  // kFollow: before the legs, the pelvis (the nearest common ancestor of the legs' upper
  // nodes) turns about up through its origin by PelvisTurnRad, its children keeping their
  // world rotations: the hip joints swing about the pelvis, every segment keeps its
  // direction, and what the turn moved the planted feet toward their goals the legs need
  // not. -1 / 0: no turn.
  int pelvis = -1;
  double pelvis_turn_budget_rad = 0.0;
  // Per rig node, 1 where ApplyFootPlan reads its world transform (the legs' nodes and their
  // parents, the hips, the pelvis and its children) or it is an ancestor of one: a frame
  // poses only those, not the arms and fingers (BuildFootPlan fills it). Empty: every node.
  std::vector<char> posed;
};

// The goal on the segment from `ankle` to `goal` nearest to `goal` at which SolveTwoBoneIk
// turns neither hip->knee nor knee->ankle more than `budget_rad`: `goal` itself when it is
// within budget, else the correction scaled by the largest such fraction (bisection; a
// continuous function of the inputs wherever the turn grows along the correction).
Vec3 GoalWithinBudget(const Vec3& hip, const Vec3& knee, const Vec3& ankle, const Vec3& goal,
                      const Vec3& straight_normal, double budget_rad);

// `apply` must be the options the output is made with (without a plan hook). legs[i]
// pairs with contacts.feet[i]; incomplete chains are skipped.
// `uncorrected` (optional): every frame of ApplyCfg(source, target, cfg, apply without its
// after_frame), made by the caller anyway; the plan then runs apply.after_frame on those
// frames instead of applying them again. The same plan either way.
Status BuildFootPlan(const RawBvh& source, const Rig& target, const Cfg& cfg, const ApplyOptions& apply,
                     const SourceContacts& contacts, const std::vector<LegChain>& legs, const Vec3& target_up,
                     double target_floor_height, const FootPlantOptions& options, FootPlan* out,
                     const TargetMotion* uncorrected = nullptr);

// The goal weight of a leg at `frame`: 1 inside a contact, smoothstep down to 0 over
// blend_frames outside; index of the contact in *contact (-1 when weight 0).
double PlantWeight(const PlantedLeg& leg, std::int64_t blend_frames, std::int64_t frame, int* contact);

// How far (along up, target units, >= 0) the body is lifted at `frame`: per leg its
// contact's raise inside a contact, linear between two contacts, the nearest contact's
// before the first and after the last; the largest over the legs. Continuous in frame.
double PlantLift(const FootPlan& plan, std::int64_t frame);

// The pelvis turn (radians, about up, right-handed) that moves the hip joints `lever_world`
// (each hip's horizontal offset from the pelvis origin) so that, weighted by `weight`
// (PlantWeight), the horizontal corrections `correction_world` the legs would make shrink
// most (least squares with every leg's lever in the denominator, so the turn fades with
// the weights), bounded softly by `budget_rad` (budget * tanh(x / budget): smooth in the
// inputs and never beyond the budget). 0 without levers or budget.
double PelvisTurnRad(const std::vector<Vec3>& lever_world, const std::vector<Vec3>& correction_world,
                     const std::vector<double>& weight, const Vec3& up, double budget_rad);

// Step 2 above, on ApplyFrame's output for `frame`.
void ApplyFootPlan(const FootPlan& plan, const Skeleton& rig, std::int64_t frame, std::vector<Transform>* target_local);

}  // namespace bvhfit
