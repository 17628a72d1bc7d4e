// Which source bone drives which target node: name heuristics plus topology.
//
// Roles come from a canonical humanoid profile modelled on Godot's
// SkeletonProfileHumanoid (56 roles). Each skeleton is analysed on its own
// (AnalyseSkeleton): names give a kind per joint (heuristics/bone_names.h), the
// hierarchy gives the trunk (hips = lowest common ancestor of both legs and the
// upper body; chest junction = where both arms and the neck meet) and the limb
// chains, and rest world positions give left/right when names do not. Two analysed
// skeletons are then paired role by role (MapSkeletons).
//
// Last, role-less joints that sit between the same two pairs on both sides pair up
// as chain joints (role "", see kChainConfidence).
//
// Where names and topology disagree the decision is:
// - Trunk junctions (Hips, the arm junction): topology wins. A joint named "Hips"
//   that is not where the legs meet the spine (Quaternius "Hips" under "Body", MHX
//   "Hips" under "Root") is not the Hips; a warning says so.
// - Roles inside a limb chain: names win (they know twist and helper segments that
//   lengths cannot tell apart); a named joint outside its chain (RobotExpressive's
//   IK feet under the root) is still accepted, with a warning.
// - Sides: names win; when the rest pose is a coherent standing pose and the
//   geometry says the other side, a warning says so.
#pragma once

#include <string>
#include <utility>
#include <vector>

#include "src/rig.h"
#include "src/rig_measure.h"
#include "src/skeleton.h"
#include "src/status.h"

namespace bvhfit {

// What a rig file says about its joints besides names and the rest pose. Every
// non-empty vector has one entry per joint; empty means "not known" (BVH sources).
struct SkeletonHints {
  // Humanoid labels the file gives (VRM humanBones), "" for none; ground truth.
  std::vector<std::string> humanoid_label;
  std::string label_source;          // "VRM 0.x" or "VRM 1.0" (decides the thumb names)
  std::vector<bool> is_skin_joint;   // glTF: a joint of the skin (false: a node above them)
};
// The hints a loaded rig carries (labels, skin membership).
SkeletonHints HintsFromRig(const Rig& rig);
// The profile role of a VRM humanoid bone name ("leftUpperLeg" -> "LeftUpperLeg"; VRM
// 0.x thumbs are one segment further out: 0.x Proximal = 1.0 Metacarpal), "" if none.
std::string RoleOfVrmLabel(const std::string& label, const std::string& label_source);

// What decided one side of a pair, for `map --json`.
struct JointEvidence {
  std::string label;          // the file's humanoid label ("" none)
  std::string name;           // the name rule ("upper arm/arm/shldr"; "" when the name said nothing)
  std::string affix_stripped; // skeleton-wide prefix/suffix cut before matching
  std::string skin;           // "joint", "not a joint" or "unknown" (BVH)
  bool zero_length = false;   // coincides with its parent at rest
};

struct BonePair {
  int source = -1;           // source joint index
  int target = -1;           // target node index
  std::string role;          // canonical humanoid role, e.g. "LeftUpperLeg"; "" for a chain joint
  double confidence = 0.0;   // 0..1
  std::string reason;        // "name pattern ...", "topology ...", "override"
  JointEvidence source_evidence, target_evidence;
  std::string geometry;      // the positions that chose among candidates ("" none)
};

struct Mapping {
  std::vector<BonePair> pairs;      // sorted by target index
  std::vector<int> unmapped_source;
  std::vector<int> unmapped_target;
  std::vector<std::string> warnings; // conflicts between names and topology, non-humanoids
  bool source_is_humanoid = true;
  bool target_is_humanoid = true;
};

// `source_name = target_name` per line, '#' comments. Errors name the line.
struct MapOverride {
  std::string source_name;
  std::string target_name;
  int line_number = 0;
  std::string file_name;  // for errors about names that the skeletons do not have
};
Status ReadMapOverrides(const std::string& path, std::vector<MapOverride>* out);
Status ParseMapOverrides(const std::string& text, const std::string& file_name, std::vector<MapOverride>* out);

struct MapOptions {
  std::vector<MapOverride> overrides;  // win over every guess
  SkeletonHints source_hints, target_hints;  // labels win over every guess but overrides
};

// Fails only for overrides naming joints that do not exist (or naming one twice).
// A non-humanoid side (a quadruped) still gets the pairs its names and topology
// suggest, but every confidence is capped at kNonHumanoidConfidence, the reason says
// so, the *_is_humanoid flag is false and a warning is added.
Status MapSkeletons(const Skeleton& source, const Skeleton& target, const MapOptions& options,
                    Mapping* out);

constexpr double kNonHumanoidConfidence = 0.3;
// Role-less joints between two paired joints ("chain joints": CMU's LowerBack,
// LHipJoint, Neck1) pair by topology with at most this confidence (0.1 less when
// the two sides have different counts and they pair by position along the path).
constexpr double kChainConfidence = 0.6;

// The canonical profile: 56 roles in Godot's order, each with its parent role
// ("" for Root). Fingers: Thumb{Metacarpal,Proximal,Distal}, and
// {Index,Middle,Ring,Little}{Proximal,Intermediate,Distal} per hand.
struct HumanoidRole {
  std::string name;
  std::string parent;
};
const std::vector<HumanoidRole>& HumanoidProfile();
int HumanoidRoleIndex(const std::string& role);  // -1 when not a profile role

// One skeleton's roles. Every vector has one entry per joint.
struct SkeletonRoles {
  std::vector<std::string> role;        // "" when the joint has no role
  std::vector<double> confidence;       // 0 when no role
  std::vector<std::string> reason;      // why the role (or why skipped)
  // Position along the hips-to-chest path (0 at the hips, 1 at the arm junction) for
  // the spine joints, -1 elsewhere. MapSkeletons pairs spine joints by it.
  std::vector<double> spine_position;
  // Position along the chest-to-head path (0 at the arm junction, 1 at the head) of the
  // joints between them, -1 elsewhere. MapSkeletons pairs the neck by it.
  std::vector<double> neck_position;
  std::vector<JointEvidence> evidence;
  std::vector<std::string> warnings;
  bool is_humanoid = true;
  bool geometry_usable = false;  // rest pose is a coherent standing pose
  bool facing_known = false;     // a forward cue (toes, knees, eyes) was found
  Vec3 up = Vec3::Zero();        // hips to head, rest world frame (when geometry_usable)
  Vec3 forward = Vec3::Zero();   // character's facing, rest world frame (when facing_known)
  Vec3 left = Vec3::Zero();      // up x forward: the character's left

  // Joint with this role, or -1.
  int Find(const std::string& role_name) const;
};

SkeletonRoles AnalyseSkeleton(const Skeleton& skeleton, const SkeletonHints& hints = {});

// The role of each joint ("" for none), e.g. for the solver to find hips, head and
// arms when detecting a standing pose.
std::vector<std::string> AssignRoles(const Skeleton& skeleton, const SkeletonHints& hints = {});

// The pelvis, upper body and legs as these roles put them, for the rest-pose measures
// (up axis, leg length: src/rig_measure.h), so that every command measures the body it
// maps. pelvis = -1 when the roles have no hips with a leg and an upper body.
BodyParts BodyPartsOf(const Skeleton& skeleton, const SkeletonRoles& roles);

}  // namespace bvhfit
