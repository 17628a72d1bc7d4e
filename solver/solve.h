// The Ceres fit: per mapped target node a world alignment rotation A, turned into the
// classic cfg's closed form (../shared/docs/cfg-format.md). A aligns what the one measure
// (cfg/bone_measure.h) judges: a body frame exactly for branching nodes (hips, chest), else
// the bone's tail direction with the minimal twist from the bone above it in the SOURCE
// tree (so a detached IK foot twists with the shin, not the root).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "cfg/cfg.h"
#include "heuristics/mapping.h"
#include "src/bvh.h"
#include "src/rig.h"

namespace bvhfit {

enum class SourcePoseKind { kRest, kFrame, kAuto };

struct SolveOptions {
  Mat3 target_from_source_axes = Mat3::Identity();  // C
  SourcePoseKind source_pose = SourcePoseKind::kRest;
  std::int64_t reference_frame = 0;                 // for kFrame
  // Written into the cfg's first (comment) line.
  std::string source_name, target_name;
  double scale = 1.0;
};

struct BoneSolveReport {
  int source = -1, target = -1;
  std::string source_name, target_name, role;
  double residual_deg = 0.0;   // limb-direction error after the fit
  std::string twist;           // how its twist was decided
  double confidence = 0.0;     // mapping confidence
};

struct SolveReport {
  std::vector<BoneSolveReport> bones;
  std::string source_pose_used;  // "rest" or "frame:N", with the reason when auto chose
  std::int64_t reference_frame = -1;  // the source pose the fit used (-1 = the zero pose)
  std::vector<std::string> notes;
  double solve_ms = 0.0;         // wall time of the Ceres solve
  int iterations = 0;
};

Status SolveCfg(const RawBvh& source, const Rig& target, const Mapping& mapping, const SolveOptions& options,
                Cfg* cfg, SolveReport* report);

// ---- Pieces of the solve, public for tests, tools and the `check` command. ----

// "rest", "frame:N" or "auto". Errors say what was expected.
Status ParseSourcePose(const std::string& text, SourcePoseKind* kind, std::int64_t* frame);

// The source in its reference pose: world rotation G and position of every BVH joint,
// already in TARGET axes (C * G * C^T, C * p). frame < 0 is the zero (rest) pose.
struct SourcePose {
  std::vector<Quat> world_rotation;
  std::vector<Vec3> world_position;
};
SourcePose SourceWorldPose(const RawBvh& source, std::int64_t frame, const Mat3& target_from_source_axes);

// Is this pose (BVH axes, Y up) a standing figure? Head above hips along up, feet below
// hips, left and right legs about the same. Uses the mapping's roles for the source
// joints. `why` says what failed (or what was seen).
bool IsStandingFigure(const std::vector<Vec3>& source_world_position, const Mapping& mapping, std::string* why);

// The reference pose `auto` picks: rest when the zero pose stands, else the first
// standing frame among the first frames, else rest. Returns the frame (-1 = rest).
std::int64_t ChooseReferenceFrame(const RawBvh& source, const Mapping& mapping, std::string* why);

// One mapped target node as the fit sees it. Directions are unit vectors; target ones
// in the target's rest world, source ones in target axes in the reference pose.
struct AlignmentNode {
  int target = -1;                 // target node index (for reports)
  int parent = -1;                 // index into the node list of the nearest mapped ancestor
  std::vector<Vec3> target_dirs;   // to each mapped child (nearest mapped descendants)
  std::vector<Vec3> source_dirs;   // the matching source segments
  bool has_tip = false;            // leaf: End Site / unmapped child direction on both sides
  Vec3 target_tip_dir = Vec3::Zero(), source_tip_dir = Vec3::Zero();
  // A body frame (cfg/bone_measure.h) fixes A completely: A = frame_alignment, exactly,
  // whatever the children say (their directions belong to two different bodies).
  bool has_frame = false;
  Quat frame_alignment = Quat::Identity();
  // Directions that fix only the twist left free by a single target_dir (several mapped
  // children whose mean is the measured direction): A = shortest arc from their Kabsch
  // rotation onto target_dirs[0] -> source_dirs[0].
  std::vector<Vec3> twist_target_dirs, twist_source_dirs;
};

struct AlignmentFit {
  std::vector<Quat> world_alignment;  // A per node
  std::vector<double> residual_deg;   // worst direction error per node after the fit
  std::vector<std::string> twist;     // how each node's twist was decided
  double solve_ms = 0.0;
  int iterations = 0;
};

struct FitOptions {
  double twist_prior_weight = 0.1;   // see TwistPriorCost (unbiased: any weight > 0)
  double tip_weight = 0.5;           // leaves' End Site direction, below real children
  double huber_scale = 0.2;          // |r| = 2 sin(theta/2): about 11.5 degrees
  bool use_ceres = true;             // false: closed-form initialisation only
};

// Nodes must be ordered parents first (parent < index). Initialises every A in closed
// form (Kabsch on several children, shortest arc from the parent's A on one, the
// parent's A on none), then refines all of them in one Ceres problem.
Status FitAlignments(const std::vector<AlignmentNode>& nodes, const FitOptions& options, AlignmentFit* out);

// Ceres runs in the module libbvhfit_ceres.so (solver/fit_ceres.h, src/module.h), loaded by
// the first fit. This loads it now: a command that will solve calls it while it waits for
// something else (retarget: while the rig is read on the other core), so the solve does not
// wait for Ceres' 17 libraries. A failure is reported by the fit that needs the module.
void PrefetchCeresModule();

// Writes a rotation as two Torque Euler triples (degrees) that multiply to it:
// M(first) * M(second) == rotation. `first_hint` (e.g. D^-1) is used as the first triple
// when given and safe; no triple has |x| near 90 degrees (gimbal-singular). Values within
// 0.01 degrees of a whole degree are snapped when the rotation error stays under
// `snap_budget_deg`.
void ReadableEulerPair(const Mat3& rotation, const Mat3* first_hint, double snap_budget_deg, EulerDeg* first,
                       EulerDeg* second);

}  // namespace bvhfit
