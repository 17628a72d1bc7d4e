// Acclaim ASF (skeleton) + AMC (motion), CMU's original mocap format, read into a RawBvh
// so that every command that takes a BVH source takes SKELETON.asf + MOTION.amc too.
// Conventions: src/conventions.h. ASF values stay in file units here (AsfSkeleton); the
// conversion to BVH (AsfAmcToBvh) is the one place where units, axes and orders change.
//
// Semantics (Acclaim ASF v1.10 and the VICON/CMU notes, "ACCLAIMdef"), column vectors:
// - Every bone's `direction` and `axis` are given in the GLOBAL frame of the rest pose
//   (no rotations at rest). A bone starts at its parent's end; the root has no length.
// - Axis angles (a1,a2,a3) with order "XYZ" are rotations about fixed global axes applied
//   in the order written: C = Rz(a3) * Ry(a2) * Rx(a1) (for "ZYX": Rx * Ry * Rz, etc.).
// - AMC rotation values of a bone are in the bone's axis frame C, applied about fixed axes in
//   the order its `dof` line lists them (CMU: "rx ry rz" -> M = Rz * Ry * Rx). The bone's
//   rotation in the parent-aligned frame is L = C * M * C^-1, and
//       world_from_bone = world_from_parent * L,  start(bone) = end(parent),
//       end(bone) = start(bone) + world_from_bone * (direction * length).
//   Translation dofs (tx ty tz) of a bone move its start by C * t in the parent-aligned frame.
// - Root: `order` lists the AMC columns and the fixed-axis order of the root's rotations
//   (M_root); `position` and `orientation` (angles in `axis` order, matrix O) are a pre-set
//   offset applied on top of the captured motion: world position = position + O * t_amc,
//   world rotation = O * M_root.
// - Units: `:units angle deg|rad` for ASF angles (axis, orientation, limits); AMC values are
//   degrees unless the AMC says :RADIANS (or the ASF says rad and the AMC says nothing).
//   `:units length L`: ASF/AMC lengths are in file units; CMU files use L = 0.45 with
//   "length * (1/0.45) inches", i.e. metres = value * 0.0254 / L (see CmuMetresPerAsfUnit).
//
// BVH layout (as amc2bvh): one joint per ASF bone plus ROOT "root", depth-first in
// :hierarchy order; joints sit at bone STARTS, so a joint's OFFSET is its parent bone's
// direction * length (zero under the root) and a leaf bone's own direction * length is its
// End Site. Every joint has three rotation channels "Zrotation Yrotation Xrotation" (BVH
// R = Rz*Ry*Rx) holding L as Euler angles (unwrapped frame to frame, so no 360 jumps); the
// root (when its order has translations) and bones with translation dofs get
// "Xposition Yposition Zposition" first. With C = I and |ry| < 90 the BVH angles are exactly
// the AMC ones (rz, ry, rx).
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "src/bvh.h"
#include "src/conventions.h"
#include "src/status.h"

namespace bvhfit {

enum class AsfDof : std::uint8_t { kTx, kTy, kTz, kRx, kRy, kRz, kL };
const char* AsfDofName(AsfDof dof);  // "tx", ...

struct AsfBone {
  std::string name;
  int id = 0;
  int parent = kNoParent;         // index into AsfSkeleton::bones; kNoParent: child of the root
  Vec3 direction = Vec3::Zero();  // unit, global rest axes (normalised from the file)
  double length = 0.0;            // ASF length units
  Vec3 axis_rad = Vec3::Zero();   // axis angles about x, y, z, radians
  std::string axis_order = "XYZ"; // fixed-axis order of axis_rad, upper case
  std::vector<AsfDof> dofs;       // in AMC column order (also the rotation order)
  // Per dof (empty when the bone gives none): rotations in radians, translations in ASF
  // length units; +-infinity when the file says inf.
  std::vector<std::array<double, 2>> limits;
  int line = 0;                   // 1-based line of its `begin`
};

struct AsfSkeleton {
  std::string file_name;
  std::string version, name, documentation;
  double mass_unit = 1.0;
  double length_unit = 1.0;        // `:units length` (CMU: 0.45)
  bool angles_in_degrees = true;   // `:units angle`
  std::vector<AsfDof> root_order;  // AMC root columns (no kL)
  std::string root_axis = "XYZ";   // fixed-axis order of root_orientation_rad
  Vec3 root_position = Vec3::Zero();         // ASF length units
  Vec3 root_orientation_rad = Vec3::Zero();
  // Depth-first in :hierarchy order (parent < index). Bones the hierarchy omits are an error.
  std::vector<AsfBone> bones;

  int Find(const std::string& bone_name) const;  // index or -1 (case-insensitive, as the spec)
};

// The motion: per frame, the root's values (root_order) then each bone's (its dofs), in
// AsfSkeleton::bones order. Rotations in radians, translations in ASF length units.
struct AmcMotion {
  std::string file_name;
  std::int64_t first_frame_number = 1;
  std::int64_t num_frames = 0;
  std::vector<int> bone_first_column;  // column of bones[i]'s first dof; root starts at 0
  int num_columns = 0;
  std::vector<double> values;          // num_frames * num_columns
  const double* Row(std::int64_t frame) const { return values.data() + frame * num_columns; }
};

// Fixed-axis rotation by `angles_rad` (about x, y, z) applied in `order` ("XYZ": X first):
// the ASF `axis`/`orientation` matrix.
Mat3 AsfAxisRotation(const Vec3& angles_rad, const std::string& order);

// `file_name` only names the file in messages ("file:line:column: expected ...").
Status ParseAsf(std::string_view text, const std::string& file_name, AsfSkeleton* out);
Status ReadAsfFile(const std::string& path, AsfSkeleton* out);
Status ParseAmc(std::string_view text, const std::string& file_name, const AsfSkeleton& skeleton,
                AmcMotion* out);
Status ReadAmcFile(const std::string& path, const AsfSkeleton& skeleton, AmcMotion* out);

struct AsfToBvhOptions {
  double length_scale = 1.0;         // BVH units per ASF length unit (1: keep ASF units)
  // Also multiply by CmuMetresPerAsfUnit (the skeleton's own `:units length`): metres out.
  bool cmu_metres = false;
  double frame_time_s = 1.0 / 120.0; // AMC has no rate; CMU captured at 120 Hz
};
// CMU's convention: metres per ASF length unit = 0.0254 / `:units length` (0.45 -> 0.05644).
double CmuMetresPerAsfUnit(const AsfSkeleton& skeleton);

Status AsfAmcToBvh(const AsfSkeleton& skeleton, const AmcMotion& motion, const AsfToBvhOptions& options,
                   RawBvh* out);
Status ReadAsfAmc(const std::string& asf_path, const std::string& amc_path, const AsfToBvhOptions& options,
                  RawBvh* out);

// A motion source wherever the CLI takes a BVH: `paths` is one .bvh, one .amc (its skeleton
// from `asf_override`, else `<stem>.asf` or CMU's `<subject>.asf` for `<subject>_<trial>.amc`
// beside it), or an .asf and an .amc in either order. Extensions are case-insensitive.
Status ReadMotionSource(const std::vector<std::string>& paths, const std::string& asf_override, RawBvh* out);
struct MotionSourceOptions {
  BvhReadOptions bvh;
  AsfToBvhOptions asf;
};
Status ReadMotionSource(const std::vector<std::string>& paths, const std::string& asf_override,
                        const MotionSourceOptions& options, RawBvh* out);
// True when the path ends in .amc or .asf (case-insensitive).
bool IsAsfAmcPath(const std::string& path);

}  // namespace bvhfit
