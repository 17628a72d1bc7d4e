// bvhfit's public C++ API: retarget BVH (or CMU ASF/AMC) motion onto a character rig
// from a program, without shelling out to the `bvhfit` command.
//
//   bvhfit::api::Source src;  bvhfit::api::Rig rig;  bvhfit::api::Mapping map;
//   bvhfit::api::Solution sol;
//   if (auto s = bvhfit::api::LoadSource("walk.bvh", {}, &src); !s) { puts(s.message.c_str()); return 2; }
//   if (auto s = bvhfit::api::LoadRig("robot.glb", {}, &rig); !s) ...
//   bvhfit::api::Map(src, rig, {}, &map);  bvhfit::api::Solve(src, rig, map, {}, &sol);
//   bvhfit::api::WriteOutput(src, rig, sol.cfg, {}, "walk_robot.glb", {});
//
// Every function is a thin layer over the code the CLI runs (tools/app): the same loaders,
// mapping, solver, apply and writers, so a result here equals the command's, and an error
// carries the message the command prints after "bvhfit: ". Nothing in this header is a
// third-party type: plain structs, std::string, std::vector, and two handles (Source, Rig)
// whose contents stay inside the library.
//
// Conventions (the library's own, src/conventions.h): right-handed, Y-up sources, column
// vectors, `world = parent * local`; lengths in the units of the file they came from
// (scaled by the solution's `scale` on the target side); quaternions as x, y, z, w (glTF's
// order); angles in a Cfg are Torque's Euler triples in degrees (see
// ../shared/docs/cfg-format.md in the source tree).
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <utility>
#include <vector>

namespace bvhfit::api {

// The library's version ("0.1.0"), the CMake project version it was built from.
const char* Version();

// The outcome of every call. `ok()` or a message exactly as the CLI prints it (without the
// "bvhfit: " prefix). When the message is about one of the call's input files, `file`
// names it, and `line`/`column` (1-based) say where when the format has lines (BVH, cfg,
// .gltf JSON, override file); 0 when the message has no location.
struct Status {
  std::string message;  // empty when ok
  std::string file;
  int line = 0;
  int column = 0;
  bool ok() const { return message.empty(); }
  explicit operator bool() const { return ok(); }
};

namespace internal {
struct SourceData;
struct RigData;
struct ApplyPlanData;
struct Access;
}  // namespace internal

// A source motion as the CLI reads it: a .bvh, or a CMU .amc with its .asf, turned Y-up
// once when its up axis is Z (`source_up`). Cheap to copy (shared, immutable).
class Source {
 public:
  Source();
  bool loaded() const;
  const std::string& path() const;
  int num_joints() const;
  const std::vector<std::string>& joint_names() const;  // file order: the cfg's first column
  std::vector<int> joint_parents() const;               // -1 for a root
  std::int64_t num_frames() const;
  double frame_time_s() const;
  const std::string& source_up_note() const;            // what --source-up chose and why
  const std::vector<std::string>& warnings() const;

 private:
  std::shared_ptr<const internal::SourceData> data_;
  friend struct internal::Access;
};

// A target rig (every format the CLI reads: .bvh, .gltf, .glb, .vrm, ... through the
// CLI's rig loader), its nodes in the order a cfg's second column and `info` use.
class Rig {
 public:
  Rig();
  bool loaded() const;
  const std::string& path() const;
  const std::string& format() const;                    // "bvh", "gltf", ...
  int num_nodes() const;
  const std::vector<std::string>& node_names() const;
  std::vector<int> node_parents() const;                // -1 for a root
  const std::vector<std::string>& warnings() const;

 private:
  std::shared_ptr<const internal::RigData> data_;
  friend struct internal::Access;
};

struct SourceOptions {
  std::string asf;                  // an .amc source's skeleton (empty: found beside it)
  std::string source_up = "auto";   // "y", "z" or "auto" (as --source-up)
};
struct RigOptions {
  std::string rest = "bind";        // glTF rest pose: "bind" (inverseBindMatrices) or "node" (TRS)
  int skin = -1;                    // glTF skin index; -1 picks the skin with the most joints
};

Status LoadSource(const std::string& path, const SourceOptions& options, Source* out);
Status LoadRig(const std::string& path, const RigOptions& options, Rig* out);

// ---- Mapping: which source joint drives which target node. ----

struct BonePair {
  int source = -1;                  // source joint index
  int target = -1;                  // target node index
  std::string source_name, target_name;
  std::string role;                 // humanoid role ("LeftUpperLeg"); "" for a chain joint
  double confidence = 0.0;          // 0..1
  std::string reason;
};
struct Mapping {
  std::vector<BonePair> pairs;      // sorted by target index; Solve uses source, target, role
  std::vector<int> unmapped_source;
  std::vector<int> unmapped_target;
  std::vector<std::string> warnings;
  bool source_is_humanoid = true;
  bool target_is_humanoid = true;
  std::string json;                 // the mapping as `bvhfit map --json` prints it (as mapped)
};
struct MapOptions {
  std::string overrides_file;       // `--map OVERRIDE.txt`: lines `source_name = target_name`
  // More overrides given directly (source name, target name); they follow the file's.
  std::vector<std::pair<std::string, std::string>> overrides;
};
Status Map(const Source& source, const Rig& rig, const MapOptions& options, Mapping* out);

// ---- The classic Torque cfg. ----

struct EulerDeg {
  double x = 0.0, y = 0.0, z = 0.0;  // degrees, Torque's M(x,y,z) = Ry(-y) Rx(-x) Rz(-z)
};
struct CfgLine {
  int source = 0;                   // source joint index
  int target = 0;                   // target node index
  EulerDeg pose_a, pose_b;          // bvhPose
  EulerDeg fix_a, fix_b;            // axesFix
  int line_number = 0;              // 1-based line of the file it came from (0 when built)
};
struct Cfg {
  std::string comment;              // first line (records C and scale when bvhfit wrote it)
  std::vector<CfgLine> lines;
  std::string file_name;            // the file it was read from, named by errors ("" when built)
};
// Reads cfg text as `apply` does; `file_name` is the name errors carry.
Status ParseCfg(const std::string& text, const std::string& file_name, Cfg* out);
Status ReadCfgFile(const std::string& path, Cfg* out);
// Exactly the text `solve -o OUT.cfg` writes.
std::string CfgText(const Cfg& cfg);
// Writes CfgText atomically (temporary file renamed into place); refuses to replace `inputs`.
Status WriteCfgFile(const std::string& path, const Cfg& cfg, const std::vector<std::string>& inputs = {});

// ---- Solve: fit the cfg (Ceres), as `bvhfit solve`. ----

struct SolveOptions {
  std::string source_pose = "rest";  // "rest", "frame:N" or "auto"
  std::string target_up = "auto";    // "y", "z" (Torque) or "auto"
  std::string scale = "auto";        // a number > 0 or "auto" (leg length ratio)
};
struct Solution {
  Cfg cfg;
  double scale = 1.0;               // target units per source unit
  double target_from_source_axes[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};  // C, row-major
  std::string report_json;          // exactly `solve --report R.json`
  std::string summary;              // the per-bone table `solve` prints
};
Status Solve(const Source& source, const Rig& rig, const Mapping& mapping, const SolveOptions& options,
             Solution* out);

// ---- Apply: the cfg applied to the source's frames, as `bvhfit apply`. ----

struct ApplyOptions {
  // "y", "z" or "auto"; empty: the C recorded in a bvhfit cfg's comment line, else auto.
  std::string target_up;
  // a number or "auto"; empty: the scale recorded in a bvhfit cfg's comment line, else auto.
  std::string scale;
  std::string floor = "source";     // "source" (feet where the source's stand) or "none" (Torque's)
  bool classic = false;             // Torque bit for bit (skipped source bones not composed)
  // After the rotation retarget, never in the cfg, not with `classic` (as `apply --feet`,
  // `--root-motion`): "follow" (the default; "none" with classic) moves each planted foot
  // as the source's moves by two-bone leg IK, "plant" holds it still, "none" leaves the legs
  // as the rotations put them;
  // "in-place" removes the hips' horizontal motion, "extract" moves it and the facing yaw
  // onto a root bone at the floor (rigs that have one; not into a .bvh output).
  std::string feet;                 // "none", "follow" or "plant"; empty: follow (none with classic)
  std::string root_motion = "keep";  // "keep", "in-place" or "extract"
  std::string stride;                // "feet", "scaled"; empty: feet (scaled with classic or without contacts)
};

// Everything an apply needs, validated and chosen once (C, scale, floor); then any frame
// can be made on its own, in any order, from any thread (the plan is immutable).
class ApplyPlan {
 public:
  ApplyPlan();
  bool ready() const;
  int num_nodes() const;
  std::int64_t num_frames() const;
  double frame_time_s() const;
  // The node whose translation follows the source's root (-1: none); every other node
  // keeps its rest translation unless it is a detached node (cfg/apply.h).
  int translation_node() const;
  double scale() const;
  const std::string& notes() const;  // C, scale and floor: what was chosen and why

 private:
  std::shared_ptr<const internal::ApplyPlanData> data_;
  friend struct internal::Access;
};
Status PrepareApply(const Source& source, const Rig& rig, const Cfg& cfg, const ApplyOptions& options,
                    ApplyPlan* out);

// Fills `count` frames starting at `first` into caller-provided arrays: per frame, per node
// (frame-major), the node's local (parent_from_node) rotation as x, y, z, w in
// `rotations_xyzw` (count * num_nodes * 4 values) and its local translation in
// `translations` (count * num_nodes * 3, target units); either may be null. Nothing is
// allocated per frame beyond one frame of scratch per call.
Status ApplyFrames(const ApplyPlan& plan, std::int64_t first, std::int64_t count, double* rotations_xyzw,
                   double* translations);

// ---- Outputs, as `apply -o`: .bvh, .gltf, .glb (glTF rigs: the rig file plus one new
// animation) or .dsq. Atomic; never replaces an input (the source, the rig and its files).
struct OutputOptions {
  std::string animation_name;       // empty: the source file's stem
  bool dsq_cyclic = false;
  bool dsq_blend = false;
  std::string torque = "t3d";       // .dsq: the engine, "t3d" or "tge" (as --torque; both read the same file)
};
Status WriteOutput(const Source& source, const Rig& rig, const Cfg& cfg, const ApplyOptions& apply,
                   const std::string& out_path, const OutputOptions& options = OutputOptions());

// ---- Check a (hand-tuned) cfg, as `bvhfit check`. ----

struct CheckOptions {
  double threshold_deg = 5.0;
  std::string target_up = "auto";
  std::string source_pose = "rest";  // of the comparison solve and the measures (as solve's)
  bool classic = false;
  std::string scale;             // the measures apply the cfg with it: "S" or "auto"; empty: the cfg's comment line
  std::string floor = "source";  // the measures' floor, as apply: "source" or "none"
};
struct CheckResult {
  int exit_code = 0;                // the command's: 0 fine, 1 a line over or a problem, 2 bad input
  std::string json;                 // `check --json`
  std::string table;                // the table `check` prints
  std::vector<std::string> bad_input;  // messages of the problems that make it bad input
};
// A cfg that `apply` would refuse (exit_code 2) is an error with the first of those
// messages, as the CLI prints it; `out` is filled all the same.
Status Check(const Source& source, const Rig& rig, const std::string& cfg_text, const std::string& cfg_name,
             const CheckOptions& options, CheckResult* out);
// Check on the text of the file `cfg_path` (read as `check --cfg` reads it).
Status CheckCfgFile(const Source& source, const Rig& rig, const std::string& cfg_path, const CheckOptions& options,
                    CheckResult* out);

}  // namespace bvhfit::api
