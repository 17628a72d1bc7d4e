// `bvhfit solve` and `bvhfit retarget` as functions (the CLI only parses options):
// load, map (heuristics/), solve (solver/), and for retarget apply (cfg/) and write.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "cfg/apply.h"
#include "cfg/bone_measure.h"
#include "cfg/cfg.h"
#include "heuristics/mapping.h"
#include "solver/solve.h"
#include "src/bvh.h"
#include "src/rig.h"

namespace bvhfit::app {

struct SolveArgs {
  std::string source;              // .bvh, or .amc (CMU ASF/AMC, src/asf.h)
  std::string asf;                 // --asf SKELETON.asf for an .amc source (else found beside it)
  std::string target;              // .bvh, .gltf, .glb
  std::string output;              // solve: OUT.cfg; retarget: OUT.{bvh,gltf,glb} (+ OUT.cfg beside it)
  std::string report;              // --report R.json (optional)
  std::string map;                 // --map OVERRIDE.txt (optional)
  std::string source_pose = "rest";  // rest | frame:N | auto
  std::string target_up = "auto";    // y | z | auto
  std::string source_up = "auto";    // y | z | auto (src/bvh_axes.h ApplySourceUp)
  std::string floor = "source";      // retarget: source | none (app.h FloorFromOption)
  std::string scale = "auto";        // S | auto
  RigLoadOptions rig;                // --rest, --skin
  bool classic = false;              // retarget: Torque exactly
  std::string feet;                  // retarget: none | follow | plant; empty: follow (tools/app/app_feet.h)
  std::string root_motion = "keep";  // retarget: keep | in-place | extract (cfg/root_motion.h)
  std::string stride;                // retarget: feet | scaled; empty: feet, scaled with --classic (cfg/root_path.h)
  std::string torque = "t3d";        // retarget .dsq output: tge | t3d (app.h CheckTorqueEngine)
  // Not a flag. retarget keeps a clip's source joint transforms, and then the written frames,
  // in memory when each fits in this many bytes: the clip is applied once, and the stride,
  // the feet, the measure and the writer read those frames. A longer clip is streamed (memory:
  // the source plus a frame). The outputs are the same either way; tests set 0 to compare.
  std::int64_t keep_frames_max_bytes = std::int64_t{64} << 20;
};

// Everything one solve produced, for the commands, the evaluator and the benchmark.
struct SolvedPair {
  RawBvh source;
  Rig rig;
  Mapping mapping;
  SolveOptions options;
  Cfg cfg;
  SolveReport report;
  std::string up_note, scale_note, source_up_note;
  // The measure (cfg/bone_measure.h) of the solved cfg as applied; empty specs until
  // MeasureSolved ran.
  BoneMeasureStats measure;
};

// The mapping's pairs as the measure takes them.
std::vector<MeasuredPair> MeasuredPairs(const Mapping& mapping);
// A (hand-made) cfg's lines as the measure takes them: each with the role the mapping
// heuristics give its target node (empty when they give none, or fail).
std::vector<MeasuredPair> MeasuredPairsForCfg(const Skeleton& source, const Skeleton& target, const Cfg& cfg);
// solve and retarget measure at most this many frames (evenly spaced) of a clip.
constexpr std::int64_t kMeasureFrames = 2000;
// Applies the solved cfg (composed unless `classic`) at up to `max_frames` evenly spaced
// frames and fills solved->measure. `floor` (optional): the options FloorFromOption set for
// the output (its root_offset and feet are used), so that the lowest-vertex figure
// describes what is written.
Status MeasureSolved(bool classic, std::int64_t max_frames, SolvedPair* solved, const ApplyOptions* floor = nullptr);
// What `solve` measures: MeasureSolved at kMeasureFrames with apply's default floor
// (`--floor source`), so the report's floor figure is the one apply would write.
Status MeasureSolvedAsApplied(SolvedPair* solved);

// The source as solve and retarget read it: a .bvh or .amc (else an error), with joints,
// turned Y-up by `source_up` (src/bvh_axes.h ApplySourceUp).
Status LoadSolveSource(const std::string& path, const std::string& asf, const std::string& source_up, RawBvh* source,
                       std::string* source_up_note);
// The solve options of `args` (source pose, C, scale, file names) for loaded inputs.
Status ChooseSolveOptions(const SolveArgs& args, const RawBvh& source, const Rig& rig, SolveOptions* options,
                          std::string* up_note, std::string* scale_note);
// Loads both files, maps and solves. Errors name the file and what was wrong.
Status LoadAndSolve(const SolveArgs& args, SolvedPair* out);
// The fit of every command and of bvhfit::api::Solve on a mapping: an empty mapping is
// refused (naming the rig), then SolveCfg. Sets out->options and out->mapping (a copy of
// `mapping` unless it is out->mapping), fills out->cfg and out->report.
Status SolveMapping(const RawBvh& source, const Rig& rig, const Mapping& mapping, const SolveOptions& options,
                    SolvedPair* out);
// Map (app_map.h MapOntoRig) + SolveMapping on loaded inputs (`c` and `scale` already chosen).
Status MapAndSolve(const RawBvh& source, const Rig& rig, const MapOptions& map_options, const SolveOptions& options,
                   SolvedPair* out);

// The per-bone table printed by both commands (with the measure when it ran).
std::string SolveSummary(const SolvedPair& solved);
// {"source":..,"target":..,"source_pose":..,"C":[[..]],"scale":..,"solve_ms":..,
//  "bones":[{"source":i,"source_name":..,"target":j,"target_name":..,"role":..,
//  "residual_deg":..,"twist":..,"confidence":..,"measure":{"kind":..,"how":..,"mean_deg":..,"max_deg":..,
//  "worst_frame":..}}],"measure":{"mean_deg":..,"p95_deg":..,"max_deg":..,"frames":..,
//  "hips_change_max_deg":..,"not_measured":[..],"feet":[{"foot":"left","source":{"slide_mean_leg_per_s":..,
//  "slide_max_leg_per_s":..,"penetration_max_leg":..},"target":{..}}]},"notes":[..],"warnings":[..]}  (null = not measured)
std::string SolveReportJson(const SolvedPair& solved);

// OUT with its extension replaced by .cfg.
std::string CfgPathBeside(const std::string& output);

// The heap retarget and batch work in (app_solve.cpp: one arena for all threads, big buffers
// kept for reuse, the first 64 MiB advised for transparent huge pages): fewer page faults, the
// same results. Once per process, at a command's entry; `bvhfit-bench retarget` and `batch`
// call it too, so that they run as the commands do.
void PrepareHeapForCommand();

// `bvhfit retarget` as a library call: load, map, solve, apply, write OUT and OUT.cfg (and
// the report), print the summary. It leaves the process's heap settings alone.
// `kept` (optional): everything it made (inputs, plans, mesh), handed to the caller instead
// of being freed on return, even on failure.
struct RetargetKept;
Status Retarget(const SolveArgs& args, std::shared_ptr<RetargetKept>* kept = nullptr);

// Exit codes: 0 written, 2 bad input (nothing written). RunRetarget is the command's entry:
// PrepareHeapForCommand, then Retarget, whose results it keeps to the process's exit.
int RunSolve(const SolveArgs& args);
int RunRetarget(const SolveArgs& args);

}  // namespace bvhfit::app
