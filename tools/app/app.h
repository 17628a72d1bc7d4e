// The application layer shared by the subcommands: option parsing helpers that several
// subcommands use (up axis, scale), and loading a motion source by extension.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "cfg/apply.h"
#include "cfg/cfg.h"
#include "heuristics/mapping.h"
#include "src/bvh.h"
#include "src/rig.h"
#include "src/status.h"

namespace bvhfit {
struct SkinnedMesh;  // src/skinned_mesh.h
}  // namespace bvhfit

namespace bvhfit::app {

// Exit codes shared by every subcommand.
constexpr int kExitOk = 0;
constexpr int kExitCheckFailed = 1;
constexpr int kExitBadInput = 2;

// Prints "bvhfit: <message>" to stderr and returns kExitBadInput.
int ReportError(const Status& status);

// `--target-up y|z|auto` (tools/app/app_options.cpp): C = identity (y), Torque's
// TorqueZUpFromYUp() (z), or GuessTargetFromSourceAxes(rig) (auto, src/rig_measure.h).
// `note` (optional) says what was chosen and why.
Status TargetAxesFromOption(const std::string& target_up, const Rig& rig, Mat3* target_from_source_axes,
                            std::string* note = nullptr);
// `--torque tge|t3d`: the engine the .dsq output is for. Both get the same bytes, because
// both read the one file cfg/dsq.h writes: DSQ version 24 (TGE/TSE's TSShape::smVersion;
// they refuse anything newer, and Torque3D's importSequences reads 19 up to its own
// version with the same layout), sequence flags Cyclic/Blend only (bits both define
// alike), nodes in the shape's order and only nodes the shape has (TGE copies keyframes
// without reordering and refuses unknown nodes; Torque3D maps by name). Node sets hold
// 32 * 64 members in both TGE 1.5 and Torque3D (tsIntegerSet.h), above cfg/dsq.h's
// kDsqMaxNodes. So the option only checks its value: anything but tge or t3d is an error.
Status CheckTorqueEngine(const std::string& torque);

// `--scale S|auto`: S > 0, or auto = target leg length / source leg length
// (EstimateLegLength on each rest skeleton along its own guessed up axis); 1 with a note
// when a leg cannot be measured.
Status ScaleFromOption(const std::string& scale, const RawBvh& source, const Rig& rig, double* target_per_source,
                       std::string* note = nullptr);

// `--floor source|none` for applying `cfg`: source (default) sets apply->root_offset so
// the target's feet stand where the source's stand: offset = (h_t - scale * h_s) along
// the target's up (GuessUpAxis), h = the root line's node height above that side's rest
// floor. h_s: the root line's source bone above the lowest joint or End Site of its
// subtree (a dummy root at the origin is no foot) in the source's standing pose (ChooseReferenceFrame: the zero pose, else the first standing
// frame); h_t: the root line's target node above RestFloorHeight (the lowest skinned
// vertex, src/rig_measure.h). A clip whose ground (the median lowest point of the root
// line's subtree) lies more than half its h_s from its origin plane (root channels at the
// hips: MakeHuman/MHX, Biovision's debug.bvh) also has that ground moved onto the target's
// floor plane. none: the plain scaled root (Torque's). Needs
// apply->scale and target_from_source_axes already chosen; `note` says what was measured.
// `rig_floor` (optional): PrepareRigFloor(rig) of this same rig, made once by a caller
// that applies many clips onto one rig (batch); the result is the same as without it.
// `floor_plan` (optional): PrepareFloorPlan(source, rig, cfg) for this hierarchy, rig and cfg,
// made once for the clips that share them (batch's ClipPlan); the same result as without it.
struct RigFloor;
struct FloorPlan;
Status FloorFromOption(const std::string& floor, const RawBvh& source, const Rig& rig, const Cfg& cfg,
                       ApplyOptions* apply, std::string* note = nullptr, const RigFloor* rig_floor = nullptr,
                       const FloorPlan* floor_plan = nullptr);

// What `--floor source` works out from the source's hierarchy, the rig and the cfg alone
// (no frame values): the mapping its standing pose is chosen with and the feet it grounds.
struct FloorPlan {
  bool mapped = false;           // MapSkeletons(BvhSkeleton(source), rig.skeleton, MapOptions{}) succeeded
  Mapping mapping;
  std::vector<int> driven_feet;  // the target feet and toes that are grounded
  std::vector<int> leg_nodes;    // every target node a leg role maps (the body lift keeps their skin up)
};
FloorPlan PrepareFloorPlan(const RawBvh& source, const Rig& rig, const Cfg& cfg);

// What `--floor source` reads of the rig alone, whatever the clip: the rest floor
// (RestFloorHeight along GuessUpAxis) and, for a glTF rig with a skin, its skinned mesh
// (LoadSkinnedMesh parses the file again) with the lowest vertex of its rest pose
// (`with_mesh` false: no mesh).
struct RigFloor {
  Vec3 up = Vec3::UnitY();
  double rest_floor_height = 0.0;
  std::string rest_floor_what;
  std::shared_ptr<const SkinnedMesh> mesh;  // null: no skin, or it does not load
  double mesh_rest_floor = 0.0;
};
RigFloor PrepareRigFloor(const Rig& rig, bool with_mesh = true);

}  // namespace bvhfit::app
