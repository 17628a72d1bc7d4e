// bvhfit-bench batch [--corpus N] [--jobs N] [--target RIG] [--format glb|bvh] [--group G] [--datasets DIR]
//
// Throughput of `bvhfit batch` (tools/app/batch.h) end to end (discovery, one solve per
// skeleton, apply, measure, atomic writes, durability, report) over a corpus the bench
// builds: the shared clips (../shared/datasets/bvh) copied round-robin to N files
// (default 2,500, about the size of the CMU library) in a temporary folder, never in the
// project. Runs each format (default both: .bvh, goal >= 2e6 bone-frames/s; .glb, goal
// >= 1e6) with 2 jobs, durability grouped (one syncfs per G outputs, default 64), then
// .bvh again with an fsync per output, so the cost of durability is measured, not
// guessed. Bone-frames: frames x cfg lines, summed over the clips that succeeded. The peer:
// three.js parsing CMU 01_01 and the rig and running retargetClip over it (no floor, feet,
// measure or writing), as bone-frames per second of one core times the jobs.
#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include <fmt/format.h>

#include "tools/app/app_solve.h"
#include "tools/app/batch.h"
#include "tools/bench/bench.h"

namespace bvhfit::bench {
namespace fs = std::filesystem;

namespace {

// The clips copied round-robin to `count` files, 100 per folder; the bytes copied.
bool MakeCorpus(const std::string& clips_dir, int count, const fs::path& corpus, double* bytes) {
  std::vector<fs::path> clips;
  std::error_code ec;
  for (const auto& e : fs::recursive_directory_iterator(clips_dir, ec)) {
    if (e.is_regular_file() && e.path().extension() == ".bvh") clips.push_back(e.path());
  }
  std::sort(clips.begin(), clips.end());
  if (clips.empty()) return false;
  *bytes = 0.0;
  for (int i = 0; i < count; ++i) {
    const fs::path& from = clips[static_cast<size_t>(i) % clips.size()];
    const fs::path dir = corpus / fmt::format("d{:03d}", i / 100);
    fs::create_directories(dir, ec);
    const fs::path to = dir / fmt::format("{:05d}_{}", i, from.filename().string());
    if (!fs::copy_file(from, to, fs::copy_options::overwrite_existing, ec)) return false;
    *bytes += static_cast<double>(fs::file_size(to, ec));
  }
  return true;
}

struct Round {
  double wall_s = 0.0, cpu_s = 0.0, bone_frames = 0.0;
  int clips = 0, failed = 0, syncs = 0, clip_plans = 0;
  double sync_s = 0.0;
  std::string load;  // the load average when the round ended
};

// User + system seconds of this process so far (every thread).
double ProcessCpuSeconds() {
  struct rusage usage {};
  ::getrusage(RUSAGE_SELF, &usage);
  return static_cast<double>(usage.ru_utime.tv_sec + usage.ru_stime.tv_sec) +
         1e-6 * static_cast<double>(usage.ru_utime.tv_usec + usage.ru_stime.tv_usec);
}

bool RunRound(app::BatchOptions options, const fs::path& out, Round* round) {
  app::PrepareHeapForCommand();  // as the command's entry sets it (once per process)
  options.output_dir = out.string();
  app::BatchReport report;
  const auto start = std::chrono::steady_clock::now();
  const double cpu_start = ProcessCpuSeconds();
  if (Status s = app::RunBatch(options, &report); !s) {
    std::fprintf(stderr, "bvhfit-bench batch: %s\n", s.message().c_str());
    return false;
  }
  round->wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  round->cpu_s = ProcessCpuSeconds() - cpu_start;
  round->load = LoadAverage();
  int shown = 0;
  for (const app::ClipReport& c : report.clips) {
    ++round->clips;
    if (c.status == "ok") {
      round->bone_frames += static_cast<double>(c.frames) * c.bones;
    } else {
      ++round->failed;
      if (shown++ < 3) std::fprintf(stderr, "  failed: %s: %s\n", c.input.c_str(), c.error.c_str());
    }
  }
  round->syncs = report.durable_syncs;
  round->sync_s = report.durable_sync_s;
  round->clip_plans = report.clip_plans;
  std::error_code ec;
  fs::remove_all(out, ec);  // keep the scratch disk use to one round
  return true;
}

struct BatchBenchArgs {
  int corpus_size = 2500, jobs = 2, group = 64;
  std::string target, format, datasets;
};

bool ParseBatchBenchArgs(const Args& args, BatchBenchArgs* out) {
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    const bool has_value = i + 1 < args.size();
    if (a == "--corpus" && has_value) {
      out->corpus_size = std::max(1, std::atoi(args[++i].c_str()));
    } else if (a == "--jobs" && has_value) {
      out->jobs = std::atoi(args[++i].c_str());
    } else if (a == "--group" && has_value) {
      out->group = std::max(1, std::atoi(args[++i].c_str()));
    } else if (a == "--target" && has_value) {
      out->target = args[++i];
    } else if (a == "--format" && has_value) {
      out->format = args[++i];
    } else if (a == "--datasets" && has_value) {
      out->datasets = args[++i];
    } else {
      std::fprintf(stderr,
                   "usage: bvhfit-bench batch [--corpus N] [--jobs N] [--target RIG] [--format glb|bvh] [--group G] "
                   "[--datasets DIR]\n");
      return false;
    }
  }
  return true;
}

// One grouped-durability round against its goal, in wall and in CPU time: on a shared
// machine the wall clock measures the other loads too, and bone-frames per CPU second x
// jobs is what the jobs would do with their cores to themselves.
void PrintGroupedRound(const std::string& format, int group, int jobs, const Round& r) {
  const double goal = format == "glb" ? 1e6 : 2e6;
  const double rate = r.bone_frames / r.wall_s;
  const double per_cpu = r.bone_frames / r.cpu_s;
  std::printf("  .%s, one syncfs per %d outputs: %.1f s wall, %.1f clips/s, %.3g bone-frames/s (goal >= %.0e: %s); "
              "%.1f s CPU (%.1f ms per clip), %.3g bone-frames per CPU second (x %d jobs = %.3g/s with the cores "
              "free); %d shared clip plans; %d syncs took %.2f s; %d of %d clips failed; at the end %s\n",
              format.c_str(), group, r.wall_s, r.clips / r.wall_s, rate, goal, rate >= goal ? "met" : "MISSED", r.cpu_s,
              1e3 * r.cpu_s / std::max(1, r.clips), per_cpu, jobs, per_cpu * jobs, r.clip_plans, r.syncs, r.sync_s,
              r.failed, r.clips, r.load.c_str());
}

// three.js's parse + retargetClip of 01_01 onto `target` as bone-frames/s of one core, and
// batch's rates over it; "not measured" with the reason when Node or three.js is missing.
void PrintThreePeer(const BatchBenchArgs& a, const fs::path& scratch, const std::vector<std::pair<std::string, double>>& rates) {
  app::SolveArgs solve_args;
  solve_args.source = a.datasets + "/bvh/assimp_cmu/01_01.bvh";
  solve_args.target = a.target;
  solve_args.source_pose = "auto";
  app::SolvedPair solved;
  double parse_s = 0.0, retarget_s = 0.0;
  std::string why;
  if (Status s = app::LoadAndSolve(solve_args, &solved); !s) {
    why = s.message();
  } else {
    ThreeRetarget(solve_args.source, a.target, solved, 3, scratch, &parse_s, &retarget_s, &why);
  }
  if (!why.empty()) {
    std::printf("  peer three.js (parse + retargetClip): not measured: %s\n", why.c_str());
    return;
  }
  const double per_core =
      static_cast<double>(solved.source.num_frames) * static_cast<double>(solved.mapping.pairs.size()) / (parse_s + retarget_s);
  std::string ratios;
  for (const auto& [format, rate] : rates) ratios += fmt::format(", .{} {:.1f}x", format, rate / (per_core * a.jobs));
  std::printf("  peer three.js (Node, start-up excluded): parse + retargetClip of 01_01 (%lld frames x %zu bones, no floor, "
              "feet, measure or writing) %.3g bone-frames/s on one core, x %d jobs = %.3g/s; batch end to end over "
              "that%s (over 1: batch is faster)\n",
              static_cast<long long>(solved.source.num_frames), solved.mapping.pairs.size(), per_core, a.jobs,
              per_core * a.jobs, ratios.c_str());
}

}  // namespace

int BenchBatch(const Args& args) {
  BatchBenchArgs a;
  if (!ParseBatchBenchArgs(args, &a)) return 2;
  if (a.datasets.empty()) a.datasets = SharedDatasetsDir();
  std::error_code dir_ec;
  if (!fs::is_directory(fs::path(a.datasets) / "bvh", dir_ec)) {
    std::fprintf(stderr, "bvhfit-bench batch: ../shared/datasets not found (use --datasets DIR)\n");
    return 2;
  }
  if (a.target.empty()) a.target = a.datasets + "/gltf/quaternius_cc0/RobotExpressive_robot.glb";
  const fs::path scratch = fs::temp_directory_path() / fmt::format("bvhfit_bench_batch_{}", ::getpid());
  struct Cleanup {
    fs::path dir;
    ~Cleanup() {
      std::error_code e;
      fs::remove_all(dir, e);
    }
  } cleanup{scratch};
  double corpus_bytes = 0.0;
  if (!MakeCorpus(a.datasets + "/bvh", a.corpus_size, scratch / "corpus", &corpus_bytes)) {
    std::fprintf(stderr, "bvhfit-bench batch: cannot build the corpus from %s/bvh in %s\n", a.datasets.c_str(),
                 scratch.c_str());
    return 2;
  }
  std::printf("batch: %d clips (%s/bvh copied round-robin, %.0f MB) onto %s, jobs %d of %u cores, %s\n", a.corpus_size,
              a.datasets.c_str(), corpus_bytes / 1e6, fs::path(a.target).filename().c_str(), a.jobs,
              std::thread::hardware_concurrency(), LoadAverage().c_str());
  app::BatchOptions options;
  options.inputs = {(scratch / "corpus").string()};
  options.targets = {a.target};
  options.driver.jobs = a.jobs;
  options.driver.progress = app::ProgressStyle::kQuiet;
  const std::vector<std::string> formats =
      a.format.empty() ? std::vector<std::string>{"bvh", "glb"} : std::vector<std::string>{a.format};
  double grouped_bvh_s = 0.0;
  std::vector<std::pair<std::string, double>> rates;  // format, bone-frames per wall second
  for (const std::string& f : formats) {
    options.format = f;
    options.durable_group = a.group;
    Round r;
    if (!RunRound(options, scratch / ("out_" + f), &r)) return 2;
    PrintGroupedRound(f, a.group, a.jobs, r);
    rates.emplace_back(f, r.bone_frames / r.wall_s);
    if (f == "bvh") grouped_bvh_s = r.wall_s;
  }
  if (grouped_bvh_s > 0) {
    options.format = "bvh";
    options.durable_group = 1;
    Round r;
    if (!RunRound(options, scratch / "out_fsync", &r)) return 2;
    std::printf("  .bvh, an fsync per output (the old way): %.1f s wall, %.1f s CPU, %.3g bone-frames/s: durability per "
                "file costs %.1f s (%.0f%%) more than grouped; at the end %s\n",
                r.wall_s, r.cpu_s, r.bone_frames / r.wall_s, r.wall_s - grouped_bvh_s,
                100.0 * (r.wall_s - grouped_bvh_s) / grouped_bvh_s, r.load.c_str());
  }
  PrintThreePeer(a, scratch, rates);
  return 0;
}

}  // namespace bvhfit::bench
