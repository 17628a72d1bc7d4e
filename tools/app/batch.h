// `bvhfit batch`: retarget a folder tree of clips onto one or more rigs.
//
// The driver is generic (discovery, sharding, a thread pool, progress, per-clip error
// isolation, --resume, report.json); RunBatch plugs in the retarget step (cfg lookup as
// Torque does, else one solve per distinct source skeleton, apply, write, measure).
// docs/batch.md describes the command, the report and how to shard a cluster job.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <string_view>
#include <vector>

#include "cfg/apply.h"
#include "cfg/bone_measure.h"
#include "cfg/cfg.h"
#include "heuristics/mapping.h"
#include "src/bvh.h"
#include "src/bvh_frames.h"
#include "src/conventions.h"
#include "src/rig.h"
#include "src/status.h"
#include "tools/app/app.h"
#include "tools/app/app_feet.h"

namespace bvhfit::app {

// One clip found on the command line.
struct BatchInput {
  std::string path;      // the file to read (the argument joined with `relative`)
  std::string relative;  // '/'-separated: below the folder argument, or the file's own name
};

// A *.bvh name that is not a clip: a FIFO, socket or device (after following links). It is
// never opened (a FIFO would block the run forever) and is listed in the report.
struct SkippedFile {
  std::string path;
  std::string relative;
  std::string reason;  // "not a regular file"
};

// Files are taken as given; folders are walked recursively for *.bvh (any case), hidden
// entries (".name") skipped. The result is sorted by `relative` (byte order), so every
// machine of a cluster sees the same list. Two inputs with the same `relative` (they would
// write the same output) are an error, as is an argument that does not exist. Only regular
// files (after following links) and dangling links (they fail when read, as a clip) are
// inputs; other *.bvh names go to `not_clips` (when given), sorted by `relative`.
Status DiscoverInputs(const std::vector<std::string>& arguments, std::vector<BatchInput>* out,
                      std::vector<SkippedFile>* not_clips = nullptr);

// `--shard I/N`: I in [0, N). A clip belongs to shard StableHash64(relative) % N. Hashing
// the relative path (not the index in the list) keeps a clip in the same shard when other
// clips are added or removed, so shard reports and --resume stay valid as a library grows.
struct Shard {
  int index = 0;
  int count = 1;
};
Status ParseShard(const std::string& text, Shard* out);
// FNV-1a, 64 bit: fixed by its definition, the same on every platform and run.
std::uint64_t StableHash64(std::string_view bytes);
bool InShard(const std::string& relative, const Shard& shard);
// The content hash of a file's bytes in report.json (input_hash, cfg_hash, rig_hash): XXH3
// 64 bit, seed 0 (xxHash 0.8; `xxhsum -H3 FILE` prints it), as 16 lowercase hex digits.
// Tens of times faster than FNV-1a, which read one byte per multiply and took 5% of a
// batch's CPU; kContentHash names it in each entry ("hash").
std::string ContentHashHex(std::string_view bytes);
inline constexpr const char* kContentHash = "xxh3-64";

// One (clip, target) result. Times in seconds, angles in degrees.
struct ClipReport {
  std::string input;        // BatchInput::relative
  std::string input_path;   // BatchInput::path
  std::string target;       // the target rig's path as given
  std::string output;       // relative to the output folder
  std::string status;       // "ok", "failed" or "skipped" (--resume found it complete)
  std::int64_t frames = 0;
  int bones = 0;            // target nodes driven by a cfg line
  double time_s = 0.0;
  double limb_error_mean_deg = 0.0;  // over every measured segment and frame
  double limb_error_max_deg = 0.0;
  std::string error;        // the message when failed
  std::string cfg;          // the cfg used: its path, or "<skeleton-hash>.cfg" in the output folder
  std::string cfg_source;   // "clip" (<motion>.cfg), "default" (default.cfg) or "solved"
  std::string skeleton;     // the source skeleton key (16 hex digits)
  // What the output was made from, for --resume (it redoes an output when any differs):
  // content hashes (ContentHashHex, of the algorithm `hash` names) of the clip, of the cfg
  // used (the clip's own / default.cfg, or the solved cfg as written) and of the target rig
  // file, and the options that change the output (BatchOptionsKey). "" = unknown (always
  // redone). Entries written before `hash` existed hold FNV-1a 64 ("fnv1a-64").
  std::string hash = kContentHash;
  std::string input_hash;
  std::string cfg_hash;
  std::string rig_hash;
  std::string options;
  // Informational (earlier versions compared these).
  std::int64_t input_size = -1;
  std::int64_t input_mtime_ns = -1;
  std::int64_t cfg_mtime_ns = -1;
};

struct BatchReport {
  std::vector<std::string> targets;
  std::string format;         // "glb", "bvh", or "" (per target default)
  Shard shard;
  std::vector<std::string> merged_from;  // --merge-reports: the files joined
  std::vector<ClipReport> clips;         // sorted by (input, target)
  std::vector<SkippedFile> skipped_files;  // *.bvh names that are not clips, sorted
  double wall_time_s = 0.0;
  // This run's group syncs (BatchOptions::durable_group) and the seconds spent in them;
  // not written to report.json.
  int durable_syncs = 0;
  double durable_sync_s = 0.0;
  // Shared ClipPlans this run made (0 without BatchOptions::share_clip_plans); not written
  // to report.json.
  int clip_plans = 0;

  int Count(std::string_view status) const;
};

std::string BatchReportToJson(const BatchReport& report);
// Errors name the file: "file:line:column: ..." for JSON that does not parse (a truncated
// report), "file: \"clips\"[i]: ..." for an entry of the wrong shape.
Status ParseBatchReport(const std::string& text, const std::string& file_name, BatchReport* out);
Status ReadBatchReport(const std::string& path, BatchReport* out);
// Joins shard reports: every clip of every report, sorted; a clip present in several keeps
// the entry of the last report that did work on it (ok/failed over skipped).
Status MergeBatchReports(const std::vector<std::string>& paths, BatchReport* merged);

// The table printed at the end: counts per status, per target, and the failures.
std::string FormatBatchSummary(const BatchReport& report);

// ---- The generic driver (tested on its own with a fake step) ----

enum class ProgressStyle { kAuto, kBar, kLines, kQuiet };  // kAuto: bar when stderr is a TTY

struct DriverOptions {
  int jobs = 0;  // worker threads; 0 = all cores
  ProgressStyle progress = ProgressStyle::kAuto;
};

// Runs step(i) for every i in [0, count) on a pool of threads. A step that throws is
// reported through `on_exception` (its message) and never stops the others. `describe(i)`
// names task i in progress lines; `status_of(i)` returns "ok"/"failed"/"skipped" after it ran.
void RunPool(int count, const DriverOptions& options, const std::function<void(int)>& step,
             const std::function<void(int, const std::string&)>& on_exception,
             const std::function<std::string(int)>& describe,
             const std::function<std::string(int)>& status_of);

// ---- bvhfit batch ----

struct BatchOptions {
  std::vector<std::string> inputs;    // files and folders
  std::vector<std::string> targets;   // one or more rigs; several => OUTDIR/<rig stem>/...
  std::string output_dir;
  std::string format;                 // "glb", "bvh", "dsq" or "" (glb for glTF targets, else bvh)
  bool resume = false;
  Shard shard;
  std::string target_up = "auto";     // as `apply --target-up`
  std::string source_up = "auto";     // as `apply --source-up` (after the skeleton key is taken)
  std::string floor = "source";       // as `apply --floor`
  std::string feet;                   // as `apply --feet` (empty: follow)
  std::string root_motion = "keep";   // as `apply --root-motion`
  std::string stride;                 // as `apply --stride` (empty: feet)
  std::string scale = "auto";         // as `apply --scale`
  std::string rest = "bind";          // as `--rest bind|node`
  std::string torque = "t3d";         // as `apply --torque tge|t3d`
  DriverOptions driver;
  // Durability (docs/batch.md): .bvh and .glb outputs are renamed into place without an
  // fsync each; after every `durable_group` finished clips (or durable_max_wait_s) one syncfs of OUTDIR's
  // filesystem makes them durable, and only then are they appended to the journal that
  // --resume trusts, and report.json is written after the last group. 1: every output is
  // fsynced by its writer before its entry is appended (.dsq and .gltf always are).
  int durable_group = 64;
  double durable_max_wait_s = 5.0;
  // true: clips with the same hierarchy (ClipHierarchyBytes), cfg and target share one
  // ClipPlan (keyed by a hash, compared in full on every hit); false: each clip makes its
  // own and its apply plan from its own options (the outputs are the same; tests compare the two).
  bool share_clip_plans = true;
};

// The output path of a clip, relative to the output folder: the input's relative path
// with the extension replaced, under "<rig stem>/" when there are several targets.
std::string BatchOutputRelative(const std::string& input_relative, const std::string& target,
                                const std::string& extension, bool several_targets);

// The key of a source skeleton: joint names, parents and OFFSETs rounded to 1e-3 file
// units, hashed to 16 hex digits. Clips with the same key share one solved cfg.
std::string SkeletonKey(const std::vector<std::string>& names, const std::vector<int>& parents,
                        const std::vector<double>& offsets_xyz);

// Runs the batch. The returned Status fails only for bad setup (exit 2: no inputs, a target
// that does not load, an output folder that cannot be made); clip failures are in `report`.
// The report is also written to OUTDIR/report.json (report.shard-I-of-N.json with --shard).
Status RunBatch(const BatchOptions& options, BatchReport* report);

// ---- The per-clip pipeline (RunBatch runs it for every clip and target) ----

// The exact hierarchy of a clip as read and turned by --source-up: every joint's name,
// parent, OFFSET, channels, first column and End Sites, the column count and the position
// mode (all that MakeApplyPlan, the scale, the mapping and the measure read besides frame
// values). Equal bytes = the same ClipPlan.
std::string ClipHierarchyBytes(const RawBvh& bvh);
// A cfg's lines (indices and the four Euler triples) as bytes; the comment is left out.
std::string CfgLinesBytes(const Cfg& cfg);

// What a (clip hierarchy, cfg, target) triple decides before any frame is looked at. Made
// once per distinct triple and shared, read-only, by every clip that has it (a library
// mostly shares one skeleton), so a clip costs only what its own frames cost.
struct ClipPlan {
  Skeleton source_skeleton;      // BvhSkeleton(source)
  double scale = 1.0;            // ScaleFromOption: the rest skeletons only
  bool mapped = false;           // MapSkeletons(.., MapOptions{}) succeeded
  Mapping mapping;               // for the measure's reference pose (ChooseReferenceFrame)
  std::vector<MeasuredPair> pairs;  // MeasuredPairsForCfg
  // MakeApplyPlan with C and `scale`; each clip copies it and sets its own root offset,
  // grounding and after_frame (what MakeApplyPlan copies from the options).
  ApplyPlan apply;
  FloorPlan floor;   // PrepareFloorPlan: --floor source's mapping and grounded feet
  SourceLegs legs;   // FindSourceLegs: the rest skeleton's legs, for the clip's contacts
};
// The cfg must be valid for both (ValidateCfg). `scale` as ScaleFromOption.
Status MakeClipPlan(const RawBvh& source, const Rig& target, const Cfg& cfg, const Mat3& target_from_source_axes,
                    const std::string& scale, ClipPlan* out);

// A worker's buffers, reused from clip to clip (the motion keeps its capacity).
struct ClipBuffers {
  ApplyPlan plan;
  ApplyScratch scratch;
  TargetMotion motion;
  // With a shared ClipPlan: the clip's joint transforms of every frame, made once for its
  // contacts, apply and measure (src/bvh_frames.h); valid only while that clip is retargeted.
  BvhLocalFrames source_frames;
  std::vector<Transform> measure_local, target_world, source_world;
  std::vector<double> errors_deg, measured_deg;
};

// The bone measure of one retargeted clip, degrees: the mean over bones and frames and the
// largest value; NaN when no bone could be measured. (The report keeps the field names it
// had when this was the older limb error.)
struct ClipMeasure {
  double limb_error_mean_deg = 0.0;
  double limb_error_max_deg = 0.0;
};
// What report.json holds of the one measure (cfg/bone_measure.h, `BuildBoneMeasures` +
// `BoneErrorsDeg` per frame: every mapped bone's world direction, leaves by their tail,
// hips/chest by body frame) on `motion` (the motion as written, applied through `plan`), at
// up to 1000 evenly spaced frames: MeasureRetarget's mean_deg and max_deg, bit for bit.
// The report carries nothing else of MeasureRetarget, so its floor, feet and hips figures
// (a skinning of the whole mesh per frame) are not computed here; `retarget` prints them.
// `source_frames` (optional): MakeBvhLocalFrames(source), read instead of the channels.
ClipMeasure MeasureClipMotion(const RawBvh& source, const Rig& target, const ClipPlan& clip_plan, const ApplyPlan& plan,
                              const TargetMotion& motion, ClipBuffers* buffers,
                              const BvhLocalFrames* source_frames = nullptr);

struct ClipOptions {
  std::string scale = "auto";        // as ScaleFromOption (used without a shared ClipPlan)
  std::string floor = "source";      // as FloorFromOption
  std::string feet;                  // as FeetFromOptions (empty: follow)
  std::string root_motion = "keep";  // as FeetFromOptions
  std::string stride;                // as FeetFromOptions (empty: feet, or scaled where there are no contacts)
  // false: without an fsync of a .bvh or .glb (OutputOptions::sync); the caller makes it durable.
  bool sync_output = true;
};
// Validates the cfg against both skeletons, applies it through `clip_plan` (made by
// MakeClipPlan for this clip's hierarchy, cfg and target; null: this clip makes its own
// and its apply plan straight from its options, as if nothing were shared), measures it and writes the
// result atomically to `output_path` (by extension: .glb/.gltf = the target file with the
// motion added, .bvh = the target skeleton). `cfg_name` names the cfg in messages.
// `rig_floor`: PrepareRigFloor(target) (tools/app/app.h), made once per rig, or null.
Status RetargetClipToFile(const RawBvh& source, const Rig& target, const RigFloor* rig_floor, const Cfg& cfg,
                          const std::string& cfg_name, const ClipPlan* clip_plan, const Mat3& target_from_source_axes,
                          const ClipOptions& options, const std::string& output_path, ClipBuffers* buffers,
                          ClipMeasure* measure);

// The report's file name in the output folder for this shard.
std::string BatchReportName(const Shard& shard);

// OUTDIR's lock (docs/batch.md "Concurrent runs"): a run without --shard holds a write lock
// on OUTDIR/.bvhfit-batch.lock; a --shard I/N run holds a read lock on it (shards of one job
// run side by side) and a write lock on OUTDIR/.bvhfit-batch.shard-I-of-N.lock. POSIX record
// locks (fcntl): the kernel drops them when the process ends, kill -9 included, and a
// refused run is told the holder's pid.
constexpr const char* kBatchLockName = ".bvhfit-batch.lock";
std::string BatchShardLockName(const Shard& shard);

// The options that change a clip's output, as recorded in ClipReport::options.
std::string BatchOptionsKey(const BatchOptions& options, const std::string& extension);

// Every joint's world position, at rest and in every frame, is finite with a finite squared
// length (a solve and the writers compute with both): OFFSETs of 1e308 are each finite but
// their sum along a chain is not. The error names the file, joint and frame.
Status CheckFiniteWorldPositions(const RawBvh& bvh, const std::string& file_name);

}  // namespace bvhfit::app
