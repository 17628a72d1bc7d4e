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

#include "src/skeleton.h"
#include "src/status.h"

namespace bvhfit {

struct BonePair {
  int source = -1;           // source joint index
  int target = -1;           // target node index
  std::string role;          // canonical humanoid role, e.g. "LeftUpperLeg"; "" for a chain joint
  double confidence = 0.0;   // 0..1
  std::string reason;        // "name pattern ...", "topology ...", "override"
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

SkeletonRoles AnalyseSkeleton(const Skeleton& skeleton);

// The role of each joint ("" for none), e.g. for the solver to find hips, head and
// arms when detecting a standing pose.
std::vector<std::string> AssignRoles(const Skeleton& skeleton);

}  // namespace bvhfit
