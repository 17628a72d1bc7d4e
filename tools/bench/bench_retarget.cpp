// bvhfit-bench retarget [SOURCE.bvh TARGET] [--reps 5]: `bvhfit retarget` as a user
// waits for it, to .glb and to .bvh (defaults: CMU 01_01 onto RobotExpressive, goal
// under 0.15 s wall each), then the same work in process, phase by phase, each the best of
// --reps in wall and in CPU time: the process's start-up and exit (`bvhfit --version`, the
// shared libraries loaded), read the clip and find its feet (one core), read the rig and its
// floor and mesh (the other core), map, solve, floor + feet + stride (beside the measure's
// preparation), the measure, apply, write,
// apply + write streamed as the command does, the summary. The command's own schedule of
// those phases (the two reads side by side, the measure beside the writer) is then set
// against the whole command, and what is left over is printed as outside the phases, so the
// split adds up. The peer: three.js `SkeletonUtils.retargetClip` in
// Node (tools/bench/three_retarget.mjs: BVHLoader + GLTFLoader parse, then retargetClip
// over the clip, Node's start-up excluded), when node and build/node_modules-three exist.
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <string>
#include <utility>
#include <vector>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "cfg/bone_measure.h"
#include "src/asf.h"
#include "src/bvh_frames.h"
#include "src/bvh_axes.h"
#include "src/io.h"
#include "tools/app/app.h"
#include "tools/app/app_apply.h"
#include "tools/app/app_feet.h"
#include "tools/app/app_solve.h"
#include "tools/app/output.h"
#include "tools/bench/bench.h"

namespace bvhfit::bench {
namespace fs = std::filesystem;
namespace {

using Clock = std::chrono::steady_clock;

// One phase's best of `reps` calls: wall seconds and the process's CPU seconds, each
// its own minimum (on a shared machine the wall time waits for other work; CPU does not).
struct PhaseTime {
  double wall_s = 0.0, cpu_s = 0.0;
};

double ProcessCpuSeconds() {
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

// A failing phase stops the bench.
bool BestSeconds(int reps, const std::function<Status()>& phase, PhaseTime* best, const char* name) {
  *best = PhaseTime{};
  for (int r = 0; r < reps; ++r) {
    const auto start = Clock::now();
    const double cpu_start = ProcessCpuSeconds();
    if (Status s = phase(); !s) {
      std::fprintf(stderr, "bvhfit-bench retarget: %s: %s\n", name, s.message().c_str());
      return false;
    }
    const double cpu = ProcessCpuSeconds() - cpu_start;
    const double t = std::chrono::duration<double>(Clock::now() - start).count();
    if (r == 0 || t < best->wall_s) best->wall_s = t;
    if (r == 0 || cpu < best->cpu_s) best->cpu_s = cpu;
  }
  return true;
}

struct WholeCommand {
  double best_wall_s = 0.0, best_cpu_s = 0.0;
  int exit_code = -1;
};

// `reps` runs of the command; the best wall and the best CPU time (each its own minimum).
WholeCommand RunBest(int reps, const std::vector<std::string>& argv) {
  WholeCommand w;
  for (int r = 0; r < reps; ++r) {
    const ProcessRun run = RunProcess(argv);
    if (run.exit_code != 0) {
      w.exit_code = run.exit_code;
      return w;
    }
    if (r == 0 || run.wall_s < w.best_wall_s) w.best_wall_s = run.wall_s;
    if (r == 0 || run.cpu_s < w.best_cpu_s) w.best_cpu_s = run.cpu_s;
  }
  w.exit_code = 0;
  return w;
}

}  // namespace

bool ThreeRetarget(const std::string& source, const std::string& target, const app::SolvedPair& solved, int reps,
                   const fs::path& scratch, double* parse_s, double* retarget_s, std::string* why) {
  const std::string node = FindOnPath("node");
  if (node.empty()) return *why = "no `node` on PATH", false;
  const fs::path bin = fs::path(SiblingBinary("bvhfit")).parent_path();
  const fs::path three = bin.parent_path() / "node_modules-three";
  std::error_code ec;
  if (!fs::exists(three / "node_modules/three/package.json", ec)) {
    return *why = "no " + three.string() + " (tools/setup.sh installs it)", false;
  }
  const fs::path script = bin.parent_path().parent_path() / "tools/bench/three_retarget.mjs";  // build/bin -> the project
  // retargetClip's names: target bone -> source bone, the mapping bvhfit found.
  nlohmann::json names = nlohmann::json::object();
  for (const BonePair& p : solved.mapping.pairs) {
    names[solved.rig.skeleton.names[p.target]] = solved.source.joints[p.source].name;
  }
  const std::string names_path = (scratch / "names.json").string();
  const std::string result_path = (scratch / "three.json").string();
  if (Status s = WriteFileAtomic(names_path, names.dump()); !s) return *why = s.message(), false;
  const std::string command = fmt::format("'{}' '{}' --three '{}' --source '{}' --target '{}' --names '{}' --reps {} > '{}'",
                                          node, script.string(), three.string(), source, target, names_path, reps,
                                          result_path);
  if (std::system(command.c_str()) != 0) return *why = "three_retarget.mjs failed: " + command, false;
  std::string text;
  if (Status s = ReadFileToString(result_path, &text); !s) return *why = s.message(), false;
  const nlohmann::json j = nlohmann::json::parse(text, nullptr, false);
  if (!j.is_object() || !j.contains("parse_s") || !j.contains("retarget_s")) {
    return *why = "three_retarget.mjs printed no times", false;
  }
  *parse_s = j["parse_s"].get<double>();
  *retarget_s = j["retarget_s"].get<double>();
  return true;
}

std::string LoadAverage() {
  // /proc files report size 0, so ReadFileToString (bounded by the size) reads nothing.
  std::ifstream in("/proc/loadavg");
  std::string text;
  if (!std::getline(in, text)) return "load average not readable";
  const size_t third_space = text.find(' ', text.find(' ', text.find(' ') + 1) + 1);
  return "load average " + text.substr(0, third_space) + " (1, 5, 15 min)";
}

namespace {

const char* const kExts[2] = {".glb", ".bvh"};

// What to retarget and how often; false (after the usage line) on other arguments.
struct RetargetBench {
  std::string source = SharedDatasetsDir() + "/bvh/assimp_cmu/01_01.bvh";
  std::string target = SharedDatasetsDir() + "/gltf/quaternius_cc0/RobotExpressive_robot.glb";
  int reps = 5;
};

bool ParseRetargetBench(const Args& args, RetargetBench* bench) {
  std::vector<std::string> files;
  for (size_t i = 0; i < args.size(); ++i) {
    if (args[i] == "--reps" && i + 1 < args.size()) {
      bench->reps = std::max(1, std::atoi(args[++i].c_str()));
    } else {
      files.push_back(args[i]);
    }
  }
  if (files.size() == 2) {
    bench->source = files[0];
    bench->target = files[1];
  } else if (!files.empty()) {
    std::fprintf(stderr, "usage: bvhfit-bench retarget [SOURCE.bvh TARGET] [--reps 5]\n");
    return false;
  }
  return true;
}

// The processes: start-up and exit with no work between (`bvhfit --version`: the dynamic
// loader with every shared library the CLI links, static initialisation, CLI11, the exit),
// then the whole command to .glb and to .bvh.
bool TimeWholeCommands(const RetargetBench& bench, const fs::path& scratch, WholeCommand* empty, WholeCommand whole[2]) {
  const std::string cli = SiblingBinary("bvhfit");
  *empty = RunBest(bench.reps, {cli, "--version"});
  if (empty->exit_code != 0) {
    std::fprintf(stderr, "bvhfit-bench retarget: `bvhfit --version` exited %d\n", empty->exit_code);
    return false;
  }
  for (int k = 0; k < 2; ++k) {
    whole[k] = RunBest(bench.reps, {cli, "retarget", bench.source, bench.target, "-o",
                                    (scratch / (std::string("out") + kExts[k])).string()});
    if (whole[k].exit_code != 0) {
      std::fprintf(stderr, "bvhfit-bench retarget: `bvhfit retarget ... -o out%s` exited %d\n", kExts[k],
                   whole[k].exit_code);
      return false;
    }
    std::printf("  whole command to %s: %.3f s wall, %.3f s CPU (goal < 0.15 s wall: %s)\n", kExts[k],
                whole[k].best_wall_s, whole[k].best_cpu_s, whole[k].best_wall_s < 0.15 ? "met" : "MISSED");
  }
  return true;
}

// The phases of `retarget` in process, in its order (tools/app/app_solve.cpp Retarget), and
// what each made for the next.
struct RetargetPhases {
  PhaseTime read, frames, source_feet, rig, rig_floor, map, solve, floor, prepare, glb_json, measure, write[2],
      streamed[2], summary;
};
struct RetargetWork {
  app::SolvedPair solved;
  MapOptions map_options;
  SolveOptions options;
  ApplyOptions apply;
  app::SourceFeet source_feet;
  app::RigFloor rig_floor;
  BvhLocalFrames frames;
  std::shared_ptr<const PreparedMeasure> measure_inputs;
  TargetMotion motion;  // every frame as written (the floor phase makes it, as the command does)
};

// Read the clip and find its feet (the clip's core), read the rig and its floor (the rig's).
bool TimeReads(const RetargetBench& bench, RetargetWork* w, RetargetPhases* t) {
  bool ok = BestSeconds(bench.reps, [&] {
    w->solved.source = RawBvh();
    if (Status s = ReadMotionSource({bench.source}, "", &w->solved.source); !s) return s;
    return ApplySourceUp("auto", &w->solved.source);
  }, &t->read, "read clip");
  ok = ok && BestSeconds(bench.reps, [&] {
    MakeBvhLocalFrames(w->solved.source, &w->frames);
    return Status::Ok();
  }, &t->frames, "source frames");
  ok = ok && BestSeconds(bench.reps, [&] {
    w->source_feet = app::FindSourceFeet(w->solved.source, &w->frames);
    return Status::Ok();
  }, &t->source_feet, "source feet");
  // Once: the process keeps the parsed glTF (LoadGltfModelShared), so a second load here
  // would time the cache, not the reading a command does.
  ok = ok && BestSeconds(1, [&] { return LoadRig(bench.target, RigLoadOptions{}, &w->solved.rig); }, &t->rig, "read rig");
  ok = ok && BestSeconds(1, [&] {
    w->rig_floor = app::PrepareRigFloor(w->solved.rig);
    return Status::Ok();
  }, &t->rig_floor, "rig floor");
  return ok;
}

// Map (with C and the scale), then solve.
bool TimeMapAndSolve(const RetargetBench& bench, RetargetWork* w, RetargetPhases* t) {
  app::SolvedPair& solved = w->solved;
  bool ok = BestSeconds(bench.reps, [&] {
    if (Status s = app::TargetAxesFromOption("auto", solved.rig, &w->options.target_from_source_axes); !s) return s;
    if (Status s = app::ScaleFromOption("auto", solved.source, solved.rig, &w->options.scale); !s) return s;
    solved.options = w->options;
    w->map_options.target_hints = HintsFromRig(solved.rig);
    return MapSkeletons(BvhSkeleton(solved.source), solved.rig.skeleton, w->map_options, &solved.mapping);
  }, &t->map, "map");
  return ok && BestSeconds(bench.reps, [&] {
    return SolveCfg(solved.source, solved.rig, solved.mapping, w->options, &solved.cfg, &solved.report);
  }, &t->solve, "solve");
}

// The floor and feet (ChooseFloorAndFeet with retarget's defaults: --floor source, --feet
// follow, --root-motion keep, --stride feet) with the clip applied once into the motion that
// is written, the measure's preparation and the .glb's rig JSON (beside them in the
// command), then the measure of the written motion.
bool TimeFloorAndMeasure(const RetargetBench& bench, const fs::path& scratch, RetargetWork* w, RetargetPhases* t) {
  app::SolvedPair& solved = w->solved;
  const std::string glb_out = (scratch / "phase.glb").string();
  bool ok = BestSeconds(bench.reps, [&] {
    w->apply = ApplyOptions();
    w->apply.target_from_source_axes = w->options.target_from_source_axes;
    w->apply.scale = w->options.scale;
    return app::ChooseFloorAndFeet("source", false, "", "keep", "", glb_out, solved.source, solved.rig, solved.cfg,
                                   &w->apply, nullptr, nullptr, &w->rig_floor, &w->source_feet, &w->motion,
                                   &w->frames);
  }, &t->floor, "floor + feet");
  const std::int64_t step =
      std::max<std::int64_t>(1, (solved.source.num_frames + app::kMeasureFrames - 1) / app::kMeasureFrames);
  ok = ok && BestSeconds(bench.reps, [&] {
    w->measure_inputs = PrepareMeasure(solved.source, solved.rig, w->options.target_from_source_axes,
                                       app::MeasuredPairs(solved.mapping), solved.report.reference_frame, step,
                                       w->rig_floor.mesh, &w->frames);
    return Status::Ok();
  }, &t->prepare, "prepare measure");
  // Once: the process keeps the JSON it made (the writer then takes it, as in the command).
  ok = ok && BestSeconds(1, [&] {
    app::PrepareGlbOutput(solved.rig);
    return Status::Ok();
  }, &t->glb_json, "glb rig JSON");
  return ok && BestSeconds(bench.reps, [&] {
    return MeasureRetarget(solved.source, solved.rig, solved.cfg, w->apply, *w->measure_inputs, &solved.measure,
                           &w->motion);
  }, &t->measure, "measure");
}

// Write the motion (as the command does with a clip that fits in memory), apply + write
// streamed (its way with a longer clip), and the summary.
bool TimeApplyAndWrite(const RetargetBench& bench, const fs::path& scratch, RetargetWork* w, RetargetPhases* t) {
  app::SolvedPair& solved = w->solved;
  bool ok = true;
  const std::string animation = fs::path(bench.source).stem().string();
  for (int k = 0; k < 2 && ok; ++k) {
    const std::string out = (scratch / (std::string("phase") + kExts[k])).string();
    ok = BestSeconds(bench.reps, [&] { return app::WriteTargetMotion(out, solved.rig, w->motion, animation); },
                     &t->write[k], "write") &&
         BestSeconds(bench.reps, [&] {
           return app::WriteAppliedMotion(out, solved.source, solved.rig, solved.cfg, w->apply, animation);
         }, &t->streamed[k], "apply + write");
  }
  // The summary as retarget prints it (to a string here: the terminal is not the command's).
  return ok && BestSeconds(bench.reps, [&] {
    const std::string text = app::SolveSummary(solved);
    return text.empty() ? Status::Error("empty summary") : Status::Ok();
  }, &t->summary, "summary");
}

void PrintPhases(const RetargetWork& w, const PhaseTime& startup, const RetargetPhases& t) {
  std::printf("  in process (%lld frames x %zu bones), best of the reps (read rig and rig floor: one cold load), "
              "ms wall / CPU:\n",
              static_cast<long long>(w.solved.source.num_frames), w.solved.cfg.lines.size());
  const std::pair<const char*, const PhaseTime*> phases[] = {
      {"start-up + exit (`bvhfit --version`, a process)", &startup},
      {"read clip", &t.read}, {"source frames (the clip's core)", &t.frames},
      {"source feet (the clip's core)", &t.source_feet}, {"read rig", &t.rig},
      {"rig floor and mesh (the rig's core)", &t.rig_floor}, {"map", &t.map}, {"solve", &t.solve},
      {"floor + apply once (2 threads) + feet + stride", &t.floor},
      {"measure: prepare (beside floor + feet)", &t.prepare}, {".glb rig JSON (beside floor + feet)", &t.glb_json},
      {"measure (beside the writer)", &t.measure},
      {"write .glb", &t.write[0]}, {"write .bvh", &t.write[1]},
      {"apply + write .glb (streamed: clips over 64 MiB)", &t.streamed[0]},
      {"apply + write .bvh (streamed: clips over 64 MiB)", &t.streamed[1]}, {"summary", &t.summary}};
  for (const auto& [name, p] : phases) std::printf("    %-50s %7.2f / %7.2f\n", name, 1e3 * p->wall_s, 1e3 * p->cpu_s);
}

// The command's schedule: the two reads side by side, then map and solve, then floor and
// feet (on two threads) beside the measure's preparation (and the .glb's rig JSON), then the
// measure beside the writer, then the summary. Wall: the longer of each side-by-side pair (a
// two-core phase: the longer of its own wall and half the CPU of all that runs beside it);
// CPU: everything. What the whole command took beyond that is printed as outside the phases,
// so the split adds up.
void PrintSchedule(const PhaseTime& startup, const RetargetPhases& t, const WholeCommand whole[2]) {
  const double reads_wall =
      std::max(t.read.wall_s + t.frames.wall_s + t.source_feet.wall_s, t.rig.wall_s + t.rig_floor.wall_s);
  const double head_wall = startup.wall_s + reads_wall + t.map.wall_s + t.solve.wall_s + t.summary.wall_s;
  double cpu = startup.cpu_s;
  for (const PhaseTime* p : {&t.read, &t.frames, &t.source_feet, &t.rig, &t.rig_floor, &t.map, &t.solve, &t.floor,
                             &t.prepare, &t.measure, &t.summary}) {
    cpu += p->cpu_s;
  }
  for (int k = 0; k < 2; ++k) {
    const double beside_cpu = t.prepare.cpu_s + (k == 0 ? t.glb_json.cpu_s : 0.0);
    const double floor_wall = std::max({t.floor.wall_s, t.prepare.wall_s, 0.5 * (t.floor.cpu_s + beside_cpu)});
    const double wall = head_wall + floor_wall + std::max(t.measure.wall_s, t.write[k].wall_s);
    const double sum_cpu = cpu + t.write[k].cpu_s + (k == 0 ? t.glb_json.cpu_s : 0.0);
    std::printf("    to %s: the phases as the command runs them %.1f ms wall / %.1f ms CPU; the whole command %.1f / "
                "%.1f; outside the phases %+.1f / %+.1f\n",
                kExts[k], 1e3 * wall, 1e3 * sum_cpu, 1e3 * whole[k].best_wall_s, 1e3 * whole[k].best_cpu_s,
                1e3 * (whole[k].best_wall_s - wall), 1e3 * (whole[k].best_cpu_s - sum_cpu));
  }
}

void PrintThreePeer(const RetargetBench& bench, const app::SolvedPair& solved, const fs::path& scratch,
                    const WholeCommand whole[2]) {
  double three_parse = 0, three_retarget = 0;
  std::string why;
  if (!ThreeRetarget(bench.source, bench.target, solved, bench.reps, scratch, &three_parse, &three_retarget, &why)) {
    std::printf("  peer three.js retargetClip: not measured: %s\n", why.c_str());
    return;
  }
  const double three = three_parse + three_retarget;
  std::printf("  peer three.js retargetClip (Node, start-up excluded): parse %.3f s + retarget %.3f s = %.3f s; "
              "three.js / bvhfit's whole command (wall): %.2f to .glb, %.2f to .bvh (over 1: bvhfit is faster)\n",
              three_parse, three_retarget, three, three / whole[0].best_wall_s, three / whole[1].best_wall_s);
  // retargetClip alone against apply alone (bvhfit-bench apply measures the latter).
  std::printf("  retargetClip alone: %.3g bone-frames/s (%lld frames x %zu mapped bones / %.3f s)\n",
              static_cast<double>(solved.source.num_frames) * solved.mapping.pairs.size() / three_retarget,
              static_cast<long long>(solved.source.num_frames), solved.mapping.pairs.size(), three_retarget);
}

}  // namespace

int BenchRetarget(const Args& args) {
  RetargetBench bench;
  if (!ParseRetargetBench(args, &bench)) return 2;
  std::error_code ec;
  const fs::path scratch = fs::temp_directory_path() / fmt::format("bvhfit_bench_retarget_{}", ::getpid());
  fs::create_directories(scratch, ec);
  struct Cleanup {
    fs::path dir;
    ~Cleanup() {
      std::error_code e;
      fs::remove_all(dir, e);
    }
  } cleanup{scratch};

  std::printf("retarget: %s onto %s, best of %d, %s\n", bench.source.c_str(), bench.target.c_str(), bench.reps,
              LoadAverage().c_str());
  WholeCommand empty, whole[2];
  if (!TimeWholeCommands(bench, scratch, &empty, whole)) return 2;
  // The heap as the command sets it up (RunRetarget), so that page faults cost here what
  // they cost there.
  app::PrepareHeapForCommand();
  RetargetWork work;
  RetargetPhases t;
  if (!TimeReads(bench, &work, &t) || !TimeMapAndSolve(bench, &work, &t) ||
      !TimeFloorAndMeasure(bench, scratch, &work, &t) || !TimeApplyAndWrite(bench, scratch, &work, &t)) {
    return 2;
  }
  const PhaseTime startup{empty.best_wall_s, empty.best_cpu_s};
  PrintPhases(work, startup, t);
  PrintSchedule(startup, t, whole);
  PrintThreePeer(bench, work.solved, scratch, whole);
  return 0;
}

}  // namespace bvhfit::bench
