#include "tools/app/app_solve.h"

#include <malloc.h>
#include <sys/mman.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <memory>
#include <mutex>
#include <thread>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "cfg/apply.h"
#include "src/asf.h"
#include "src/bvh_frames.h"
#include "src/bvh_axes.h"
#include "src/io.h"
#include "tools/app/app.h"
#include "tools/app/app_apply.h"
#include "tools/app/app_convert.h"
#include "tools/app/app_feet.h"
#include "tools/app/app_map.h"
#include "tools/app/output.h"
#include "tools/app/output_assimp.h"

namespace bvhfit::app {
namespace {

std::string Lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

std::string FileName(const std::string& path) { return std::filesystem::path(path).filename().string(); }

// Starts `work` on a second core; the status lands in `*out` once the thread is joined.
// An exception may not leave a thread, so it becomes the error, after `what`.
std::thread OnSecondCore(const std::string& what, std::function<Status()> work, Status* out) {
  return std::thread([what, work = std::move(work), out] {
    try {
      *out = work();
    } catch (const std::exception& e) {
      *out = Status::Error(fmt::format("{}: {}", what, e.what()));
    }
  });
}

}  // namespace

// The heap one retarget or batch works in (issue 16). A first touch of a 4 KiB page costs
// about 10 us on the VMs measured, and retarget touched 40 MB that way: 10,000 faults, a
// third of its CPU time; batch, whose clips differ in size, faulted in each clip's buffers
// anew (18% of its CPU, measured with glibc's tunables). So: one heap for all workers (a second arena would fault in its own pages for what
// the main one has free), big buffers from it rather than from fresh mmaps (each one faulted
// anew), nothing given back to the kernel before exit, and the first 64 MiB of it advised
// for transparent huge pages, one fault per 2 MiB where the kernel allows it (madvise mode;
// with THP off it is plain 4 KiB pages). Outputs do not depend on any of it. Once per process.
void PrepareHeapForCommand() {
  static std::once_flag once;
  std::call_once(once, [] {
    constexpr size_t kMiB = size_t{1} << 20;
    mallopt(M_ARENA_MAX, 1);
    mallopt(M_MMAP_THRESHOLD, static_cast<int>(32 * kMiB));  // a 1 GB clip's arrays still get their own maps
    mallopt(M_TRIM_THRESHOLD, static_cast<int>(512 * kMiB));
    mallopt(M_TOP_PAD, static_cast<int>(64 * kMiB));
    char* const before = static_cast<char*>(::sbrk(0));
    void* volatile grow = std::malloc(kMiB);  // extends the heap by the pad: [before, after); volatile: kept
    char* const after = static_cast<char*>(::sbrk(0));
    std::free(grow);
    mallopt(M_TOP_PAD, static_cast<int>(4 * kMiB));  // later growth in ordinary steps
    constexpr uintptr_t kHuge = 2 * kMiB;
    const uintptr_t begin = (reinterpret_cast<uintptr_t>(before) + kHuge - 1) / kHuge * kHuge;
    const uintptr_t end = reinterpret_cast<uintptr_t>(after) / kHuge * kHuge;
    if (before != reinterpret_cast<char*>(-1) && end > begin) {
      ::madvise(reinterpret_cast<void*>(begin), end - begin, MADV_HUGEPAGE);  // advice: failure changes nothing
    }
  });
}

namespace {

// What retarget needs of one input alone, made right after that input is read, on its core,
// while the other one is still being read: the rig's floor and skinned mesh (for --floor and
// the measure), the source's legs and contacts (for --stride feet and --feet plant).
struct PreparedInputs {
  RigFloor rig_floor;
  bool source_feet_found = false;  // source_feet was made (the options need contacts)
  SourceFeet source_feet;
  BvhLocalFrames source_frames;  // made when they fit SolveArgs::keep_frames_max_bytes
  const BvhLocalFrames* Frames() const { return source_frames.num_frames > 0 ? &source_frames : nullptr; }
};

// Whether `count` transforms fit in `max_bytes`.
bool TransformsFit(std::int64_t count, std::int64_t max_bytes) {
  return count >= 0 && max_bytes > 0 &&
         count <= max_bytes / static_cast<std::int64_t>(sizeof(Transform));
}

// Whether FeetFromOptions will look for the source's contacts with these options.
bool NeedsSourceFeet(const SolveArgs& args) {
  const bool feet = args.feet.empty() ? !args.classic : args.feet != "none";  // "": follow, none with --classic
  const bool stride = args.stride.empty() ? !args.classic : args.stride == "feet";
  return feet || stride;
}

// Reads the inputs and chooses C and the scale; nothing is written. `prepared` (optional):
// filled as well.
Status LoadInputs(const SolveArgs& args, RawBvh* source, Rig* rig, MapOptions* map_options, SolveOptions* options,
                  std::string* up_note, std::string* scale_note, std::string* source_up_note,
                  PreparedInputs* prepared = nullptr) {
  // The two reads share nothing, so the rig is read on a second core while the clip is
  // parsed; the source's error, when both fail, is still the one reported, as before.
  Status rig_status;
  std::thread rig_reader = OnSecondCore(
      args.target,
      [&] {
        Status s = LoadRig(args.target, args.rig, rig);
        if (s && prepared) prepared->rig_floor = PrepareRigFloor(*rig);
        return s;
      },
      &rig_status);
  const Status source_status = LoadSolveSource(args.source, args.asf, args.source_up, source, source_up_note);
  if (source_status && prepared && source->num_frames > 0 &&
      TransformsFit(source->num_frames * source->num_joints(), args.keep_frames_max_bytes)) {
    MakeBvhLocalFrames(*source, &prepared->source_frames);
  }
  if (source_status && prepared && NeedsSourceFeet(args)) {
    prepared->source_feet = FindSourceFeet(*source, prepared->Frames());
    prepared->source_feet_found = true;
  }
  PrefetchCeresModule();  // while the rig is read: the solve then finds Ceres loaded (solver/solve.h)
  rig_reader.join();
  if (!source_status) return source_status;
  if (!rig_status) return rig_status;
  if (!args.map.empty()) {
    if (Status s = ReadMapOverrides(args.map, &map_options->overrides); !s) return s;
  }
  return ChooseSolveOptions(args, *source, *rig, options, up_note, scale_note);
}

}  // namespace

Status LoadSolveSource(const std::string& path, const std::string& asf, const std::string& source_up, RawBvh* source,
                       std::string* source_up_note) {
  const std::string source_ext = Lower(std::filesystem::path(path).extension().string());
  if (source_ext != ".bvh" && source_ext != ".amc") {
    return Status::Error(fmt::format("{}: expected a .bvh (or CMU .amc) source motion", path));
  }
  if (Status s = ReadMotionSource({path}, asf, source); !s) return s;
  if (source->joints.empty()) return Status::Error(fmt::format("{}: the BVH has no joints", path));
  return ApplySourceUp(source_up, source, source_up_note);
}

Status ChooseSolveOptions(const SolveArgs& args, const RawBvh& source, const Rig& rig, SolveOptions* options,
                          std::string* up_note, std::string* scale_note) {
  if (Status s = ParseSourcePose(args.source_pose, &options->source_pose, &options->reference_frame); !s) return s;
  if (Status s = TargetAxesFromOption(args.target_up, rig, &options->target_from_source_axes, up_note); !s) return s;
  if (Status s = ScaleFromOption(args.scale, source, rig, &options->scale, scale_note); !s) return s;
  options->source_name = FileName(args.source);
  options->target_name = FileName(args.target);
  return Status::Ok();
}

Status SolveMapping(const RawBvh& source, const Rig& rig, const Mapping& mapping, const SolveOptions& options,
                    SolvedPair* out) {
  out->options = options;
  if (&mapping != &out->mapping) out->mapping = mapping;
  if (out->mapping.pairs.empty()) {
    return Status::Error(fmt::format("{}: no source bone could be mapped to a node of the target (try --map)",
                                     rig.path));
  }
  return SolveCfg(source, rig, out->mapping, options, &out->cfg, &out->report);
}

Status MapAndSolve(const RawBvh& source, const Rig& rig, const MapOptions& map_options, const SolveOptions& options,
                   SolvedPair* out) {
  if (Status s = MapOntoRig(BvhSkeleton(source), rig, map_options, &out->mapping); !s) return s;
  return SolveMapping(source, rig, out->mapping, options, out);
}

namespace {

Status LoadAndSolveWith(const SolveArgs& args, SolvedPair* out, PreparedInputs* prepared) {
  MapOptions map_options;
  SolveOptions options;
  if (Status s = LoadInputs(args, &out->source, &out->rig, &map_options, &options, &out->up_note, &out->scale_note,
                            &out->source_up_note, prepared);
      !s) {
    return s;
  }
  return MapAndSolve(out->source, out->rig, map_options, options, out);
}

}  // namespace

Status LoadAndSolve(const SolveArgs& args, SolvedPair* out) { return LoadAndSolveWith(args, out, nullptr); }

std::vector<MeasuredPair> MeasuredPairs(const Mapping& mapping) {
  std::vector<MeasuredPair> pairs;
  for (const BonePair& p : mapping.pairs) pairs.push_back(MeasuredPair{p.source, p.target, p.role});
  return pairs;
}

std::vector<MeasuredPair> MeasuredPairsForCfg(const Skeleton& source, const Skeleton& target, const Cfg& cfg) {
  Mapping mapping;
  std::vector<std::string> role_of_target(target.size());
  if (MapSkeletons(source, target, MapOptions{}, &mapping)) {
    for (const BonePair& p : mapping.pairs) {
      if (p.target >= 0 && p.target < target.size()) role_of_target[p.target] = p.role;
    }
  }
  std::vector<MeasuredPair> pairs;
  for (const CfgLine& line : cfg.lines) {
    const bool in_range = line.target >= 0 && line.target < target.size();
    pairs.push_back(MeasuredPair{line.source, line.target, in_range ? role_of_target[line.target] : ""});
  }
  return pairs;
}

Status MeasureSolved(bool classic, std::int64_t max_frames, SolvedPair* solved, const ApplyOptions* floor) {
  ApplyOptions apply;
  apply.target_from_source_axes = solved->options.target_from_source_axes;
  apply.scale = solved->options.scale;
  apply.classic = classic;
  if (floor) apply.root_offset = floor->root_offset, apply.feet = floor->feet, apply.floor_height = floor->floor_height;
  const std::int64_t step = std::max<std::int64_t>(1, (solved->source.num_frames + max_frames - 1) / max_frames);
  return MeasureRetarget(solved->source, solved->rig, solved->cfg, apply, MeasuredPairs(solved->mapping),
                         solved->report.reference_frame, step, &solved->measure);
}

Status MeasureSolvedAsApplied(SolvedPair* solved) {
  // The floor figure as `apply` with its default --floor source would write it.
  ApplyOptions apply;
  apply.target_from_source_axes = solved->options.target_from_source_axes;
  apply.scale = solved->options.scale;
  if (Status s = FloorFromOption("source", solved->source, solved->rig, solved->cfg, &apply); !s) return s;
  return MeasureSolved(false, kMeasureFrames, solved, &apply);
}

namespace {

// The measure of one bone for the table: "mean/max" or why it has none.
std::string BoneMeasureText(const SolvedPair& solved, int target) {
  const BoneMeasureStats& m = solved.measure;
  for (size_t i = 0; i < m.specs.size(); ++i) {
    if (m.specs[i].target != target) continue;
    if (m.specs[i].kind == BoneMeasureKind::kNotMeasured) return "not measured";
    if (m.bones[i].frames == 0) return "no length";
    return fmt::format("{:.2f}/{:.2f}", m.bones[i].mean_deg, m.bones[i].max_deg);
  }
  return "";
}

nlohmann::json Number(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); }

}  // namespace

std::string SolveSummary(const SolvedPair& solved) {
  std::string s;
  s += fmt::format("source pose: {}\n", solved.report.source_pose_used);
  if (!solved.source_up_note.empty()) s += fmt::format("  source up: {}\n", solved.source_up_note);
  s += fmt::format("  C = {} \n", solved.up_note);
  s += fmt::format("  scale = {:.6g} ({})\n", solved.options.scale, solved.scale_note);
  const bool measured = !solved.measure.specs.empty();
  s += fmt::format("{:>4} {:<22} {:>4} {:<22} {:<16} {:>8} {:>5} {:>13}  {}\n", "src", "source bone", "tgt",
                   "target node", "role", "resid°", "conf", measured ? "mean/max°" : "", "twist");
  for (const BoneSolveReport& b : solved.report.bones) {
    s += fmt::format("{:>4} {:<22} {:>4} {:<22} {:<16} {:>8.3f} {:>5.2f} {:>13}  {}\n", b.source, b.source_name,
                     b.target, b.target_name, b.role.empty() ? "(chain)" : b.role, b.residual_deg, b.confidence,
                     measured ? BoneMeasureText(solved, b.target) : "", b.twist);
  }
  if (measured) {
    s += FormatMeasureLine(solved.measure) + "\n";
    s += FormatFloorLine(solved.measure) + "\n";
    for (const FootMeasure& foot : solved.measure.feet) s += "feet: " + FormatFootMeasure(foot) + "\n";
    for (const std::string& n : solved.measure.not_measured) s += "not measured: " + n + "\n";
  }
  s += fmt::format("{} bones, solve {:.2f} ms ({} iterations)\n", solved.report.bones.size(), solved.report.solve_ms,
                   solved.report.iterations);
  for (const std::string& n : solved.report.notes) s += "note: " + n + "\n";
  return s;
}

std::string SolveReportJson(const SolvedPair& solved) {
  nlohmann::json j;
  j["source"] = solved.options.source_name;
  j["target"] = solved.options.target_name;
  j["source_pose"] = solved.report.source_pose_used;
  j["source_up"] = solved.source_up_note;
  const Mat3& c = solved.options.target_from_source_axes;
  j["C"] = {{c(0, 0), c(0, 1), c(0, 2)}, {c(1, 0), c(1, 1), c(1, 2)}, {c(2, 0), c(2, 1), c(2, 2)}};
  j["scale"] = solved.options.scale;
  j["solve_ms"] = solved.report.solve_ms;
  j["iterations"] = solved.report.iterations;
  const BoneMeasureStats& m = solved.measure;
  nlohmann::json bones = nlohmann::json::array();
  for (const BoneSolveReport& b : solved.report.bones) {
    nlohmann::json bone = {{"source", b.source},
                           {"source_name", b.source_name},
                           {"target", b.target},
                           {"target_name", b.target_name},
                           {"role", b.role},
                           {"residual_deg", b.residual_deg},
                           {"twist", b.twist},
                           {"confidence", b.confidence}};
    for (size_t i = 0; i < m.specs.size(); ++i) {
      if (m.specs[i].target != b.target) continue;
      const char* kind = m.specs[i].kind == BoneMeasureKind::kSegment     ? "segment"
                         : m.specs[i].kind == BoneMeasureKind::kBodyFrame ? "body-frame"
                                                                           : "not-measured";
      bone["measure"] = {{"kind", kind},
                         {"how", m.specs[i].how},
                         {"mean_deg", Number(m.bones[i].mean_deg)},
                         {"max_deg", Number(m.bones[i].max_deg)},
                         {"worst_frame", m.bones[i].worst_frame}};
    }
    bones.push_back(bone);
  }
  j["bones"] = bones;
  if (!m.specs.empty()) {
    j["measure"] = {{"mean_deg", Number(m.mean_deg)},
                    {"p95_deg", Number(m.p95_deg)},
                    {"max_deg", Number(m.max_deg)},
                    {"frames", m.frames},
                    {"hips_change_max_deg", Number(m.hips_change_max_deg)},
                    {"hips_change_frames_over_5", m.hips_change_frames_over_5},
                    {"floor",
                     {{"min_leg", Number(m.floor_min_leg)},
                      {"mean_leg", Number(m.floor_mean_leg)},
                      {"worst_frame", m.floor_worst_frame},
                      {"worst_joint", m.floor_worst_joint},
                      {"whole_mesh_min_leg", Number(m.floor_any_min_leg)},
                      {"whole_mesh_worst_joint", m.floor_any_worst_joint},
                      {"how", m.floor_how},
                      {"source_min_leg", Number(m.source_floor_min_leg)}}},
                    {"not_measured", m.not_measured}};
    nlohmann::json feet = nlohmann::json::array();
    for (const FootMeasure& f : m.feet) {
      auto side = [](const FootSideMeasure& x) {
        return nlohmann::json{{"slide_mean_leg_per_s", Number(x.slide_mean_leg_per_s)},
                              {"slide_max_leg_per_s", Number(x.slide_max_leg_per_s)},
                              {"penetration_max_leg", Number(x.penetration_max_leg)}};
      };
      feet.push_back({{"foot", f.name}, {"source", side(f.source)}, {"target", side(f.target)}});
    }
    j["measure"]["feet"] = feet;
  }
  j["notes"] = solved.report.notes;
  j["warnings"] = solved.mapping.warnings;
  return j.dump(2) + "\n";
}

std::string CfgPathBeside(const std::string& output) {
  return std::filesystem::path(output).replace_extension(".cfg").string();
}

namespace {

Status Solve(const SolveArgs& args) {
  if (Lower(std::filesystem::path(args.output).extension().string()) != ".cfg") {
    return Status::Error(fmt::format("{}: expected a .cfg output", args.output));
  }
  std::vector<std::string> inputs = {args.source, args.target};
  if (!args.map.empty()) inputs.push_back(args.map);
  if (!args.asf.empty()) inputs.push_back(args.asf);
  if (Status s = CheckOutputNotInput(args.output, inputs); !s) return s;
  if (!args.report.empty()) {
    if (Status s = CheckOutputNotInput(args.report, inputs); !s) return s;
  }
  SolvedPair solved;
  if (Status s = LoadAndSolve(args, &solved); !s) return s;
  for (const std::string& out : {args.output, args.report}) {  // the rig's buffers and images too
    if (out.empty()) continue;
    if (Status s = CheckOutputNotInput(out, solved.rig.files); !s) return s;
  }
  if (Status s = MeasureSolvedAsApplied(&solved); !s) return s;
  AtomicFile cfg_file, report_file;
  if (Status s = StageFileAtomic(args.output, WriteCfg(solved.cfg), &cfg_file); !s) return s;
  if (!args.report.empty()) {
    if (Status s = StageFileAtomic(args.report, SolveReportJson(solved), &report_file); !s) return s;
  }
  if (Status s = cfg_file.Publish(); !s) return s;
  if (!args.report.empty()) {
    if (Status s = report_file.Publish(); !s) {
      std::remove(args.output.c_str());
      return s;
    }
  }
  for (const std::string& w : solved.mapping.warnings) std::fprintf(stderr, "bvhfit: warning: %s\n", w.c_str());
  std::printf("solve: %s onto %s\n%s", args.source.c_str(), args.target.c_str(), SolveSummary(solved).c_str());
  std::printf("  wrote %s\n", args.output.c_str());
  if (!args.report.empty()) std::printf("  wrote %s\n", args.report.c_str());
  return Status::Ok();
}

}  // namespace

// Everything one retarget made, in one place, so that its caller chooses when it is freed.
struct RetargetKept {
  SolvedPair solved;
  PreparedInputs prepared;
  ApplyOptions apply;
  FeetSetup feet;
  std::shared_ptr<const PreparedMeasure> measure_inputs;
  TargetMotion written;  // every frame as written, when the clip is kept in memory
};

namespace {

// A thread that every way out of its scope waits for (the work reads the scope's data).
struct JoinedThread {
  std::thread thread;
  ~JoinedThread() { Join(); }
  void Join() {
    if (thread.joinable()) thread.join();
  }
};

// The output's format, and that no output (animation, cfg, report) is one of the inputs.
Status CheckRetargetOutputs(const SolveArgs& args, const std::string& ext, const std::string& cfg_path) {
  if (ext != ".bvh" && ext != ".gltf" && ext != ".glb" && ext != ".dsq" && !IsAssimpOutputPath(args.output)) {
    return Status::Error(fmt::format(
        "{}: unknown output format '{}'; expected .bvh, .gltf, .glb, .dsq or .vrma (.dae or .fbx onto an Assimp rig)",
        args.output, ext));
  }
  std::vector<std::string> inputs = {args.source, args.target};
  if (!args.map.empty()) inputs.push_back(args.map);
  if (!args.asf.empty()) inputs.push_back(args.asf);
  for (const std::string& out : {args.output, cfg_path, args.report}) {
    if (out.empty()) continue;
    if (Status s = CheckOutputNotInput(out, inputs); !s) return s;
  }
  return Status::Ok();
}

// The checks that need the loaded inputs: no output is one of the rig's files, frames to
// retarget, an output format the rig can take.
Status CheckLoadedRetarget(const SolveArgs& args, const std::string& cfg_path, const SolvedPair& solved) {
  for (const std::string& out : {args.output, cfg_path, args.report}) {  // the rig's buffers and images too
    if (out.empty()) continue;
    if (Status s = CheckOutputNotInput(out, solved.rig.files); !s) return s;
  }
  if (solved.source.num_frames < 1) {
    return Status::Error(fmt::format("{}: the BVH has no frames to retarget", args.source));
  }
  return CheckOutputSuitsRig(args.output, args.target, solved.rig);
}

// The floor, feet and stride (state->apply, state->feet), with the clip applied once into
// state->written when it fits; meanwhile the second core prepares what the measure needs of
// the source, the rig and C alone (state->measure_inputs).
Status ChooseRetargetMotion(const SolveArgs& args, RetargetKept* state, TargetMotion** written,
                            std::string* floor_note) {
  SolvedPair& solved = state->solved;
  PreparedInputs& prepared = state->prepared;
  ApplyOptions& apply = state->apply;  // C and scale as solved, then what `apply` chooses after them
  apply.target_from_source_axes = solved.options.target_from_source_axes;
  apply.scale = solved.options.scale;
  Status measure_prepared;
  JoinedThread preparer{OnSecondCore(
      args.output + ": preparing the measure",
      [&] {
        state->measure_inputs = PrepareMeasure(
            solved.source, solved.rig, solved.options.target_from_source_axes, MeasuredPairs(solved.mapping),
            solved.report.reference_frame,
            std::max<std::int64_t>(1, (solved.source.num_frames + kMeasureFrames - 1) / kMeasureFrames),
            prepared.rig_floor.mesh, prepared.Frames());
        return Status::Ok();
      },
      &measure_prepared)};
  *written = TransformsFit(solved.source.num_frames * solved.rig.skeleton.size(), args.keep_frames_max_bytes)
                 ? &state->written
                 : nullptr;
  const Status chosen = ChooseFloorAndFeet(args.floor, args.classic, args.feet, args.root_motion, args.stride,
                                           args.output, solved.source, solved.rig, solved.cfg, &apply, floor_note,
                                           &state->feet, &prepared.rig_floor,
                                           prepared.source_feet_found ? &prepared.source_feet : nullptr, *written,
                                           prepared.Frames());
  preparer.Join();
  if (!chosen) return chosen;
  return measure_prepared;
}

// The animation written (from `written` when kept, else streamed) while the second core
// measures it: the measure reads what the writer reads and nothing writes either. Then the
// cfg and report (staged before, durable under temporary names) are put in place: the
// outputs succeed or fail together, and a later failure takes the animation away again.
Status WriteRetarget(const SolveArgs& args, const std::string& cfg_path, const TargetMotion* written,
                     JoinedThread* glb_preparer, RetargetKept* state) {
  SolvedPair& solved = state->solved;
  const std::string animation = std::filesystem::path(args.source).stem().string();
  Status measured;
  JoinedThread measurer{OnSecondCore(
      args.output + ": measuring the retarget",
      [&] {
        return MeasureRetarget(solved.source, solved.rig, solved.cfg, state->apply, *state->measure_inputs,
                               &solved.measure, written);
      },
      &measured)};
  AtomicFile cfg_file, report_file;
  Status wrote = StageFileAtomic(cfg_path, WriteCfg(solved.cfg), &cfg_file);
  glb_preparer->Join();
  if (wrote) {
    wrote = written ? WriteTargetMotion(args.output, solved.rig, *written, animation)
                    : WriteAppliedMotion(args.output, solved.source, solved.rig, solved.cfg, state->apply, animation);
  }
  measurer.Join();
  if (!wrote) return wrote;
  Status published = measured;
  if (published && !args.report.empty()) {
    published = StageFileAtomic(args.report, SolveReportJson(solved), &report_file);
  }
  if (published) published = cfg_file.Publish();
  if (published && !args.report.empty()) published = report_file.Publish();
  if (!published) std::remove(args.output.c_str());
  return published;
}

void PrintRetarget(const SolveArgs& args, const std::string& cfg_path, const std::string& floor_note,
                   const RetargetKept& state) {
  const SolvedPair& solved = state.solved;
  for (const std::string& w : solved.mapping.warnings) std::fprintf(stderr, "bvhfit: warning: %s\n", w.c_str());
  for (const std::string& w : solved.rig.warnings) std::fprintf(stderr, "bvhfit: warning: %s\n", w.c_str());
  std::printf("retarget: %s (%lld frames) onto %s\n%s", args.source.c_str(),
              static_cast<long long>(solved.source.num_frames), args.target.c_str(), SolveSummary(solved).c_str());
  std::printf("  mode = %s\n", args.classic ? "classic (Torque exactly)" : "composed (skipped source bones folded in)");
  std::printf("  floor: %s\n", floor_note.c_str());
  std::printf("  %s\n", state.feet.note.c_str());
  std::printf("  wrote %s (animation \"%s\")\n  wrote %s\n", args.output.c_str(),
              std::filesystem::path(args.source).stem().string().c_str(), cfg_path.c_str());
  if (!args.report.empty()) std::printf("  wrote %s\n", args.report.c_str());
}

}  // namespace

Status Retarget(const SolveArgs& args, std::shared_ptr<RetargetKept>* kept) {
  const std::string ext = Lower(std::filesystem::path(args.output).extension().string());
  if (Status s = CheckTorqueEngine(args.torque); !s) return s;
  if (ext == ".vrma") return RetargetToVrma({args.source}, args.asf, args.target, args.rig, args.source_up, args.output);
  const std::string cfg_path = CfgPathBeside(args.output);
  if (Status s = CheckRetargetOutputs(args, ext, cfg_path); !s) return s;
  auto state = std::make_shared<RetargetKept>();
  if (kept) *kept = state;
  if (Status s = LoadAndSolveWith(args, &state->solved, &state->prepared); !s) return s;
  if (Status s = CheckLoadedRetarget(args, cfg_path, state->solved); !s) return s;
  // The rig's part of a .glb is made on the second core while the motion is made here.
  Status glb_prepared;
  JoinedThread glb_preparer;
  if (ext == ".glb") {
    glb_preparer.thread = OnSecondCore(
        args.output,
        [&] {
          PrepareGlbOutput(state->solved.rig);
          return Status::Ok();
        },
        &glb_prepared);
  }
  TargetMotion* written = nullptr;
  std::string floor_note;
  if (Status s = ChooseRetargetMotion(args, state.get(), &written, &floor_note); !s) return s;
  if (Status s = WriteRetarget(args, cfg_path, written, &glb_preparer, state.get()); !s) return s;
  PrintRetarget(args, cfg_path, floor_note, *state);
  return Status::Ok();
}

int RunSolve(const SolveArgs& args) {
  if (Status s = Solve(args); !s) return ReportError(s);
  return kExitOk;
}

int RunRetarget(const SolveArgs& args) {
  // The process: the heap set up for this one job, and what the retarget made left to the
  // exit instead of being freed one allocation at a time (reachable from here, so no leak
  // checker reports it).
  PrepareHeapForCommand();
  static auto* kept = new std::shared_ptr<RetargetKept>();
  if (Status s = Retarget(args, kept); !s) return ReportError(s);
  return kExitOk;
}

}  // namespace bvhfit::app
