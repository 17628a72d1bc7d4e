// bvhfit-bench batch [--seconds S] [--jobs N] [--target RIG] [--format glb|bvh] [--datasets DIR]
//
// Throughput of `bvhfit batch` (tools/app/batch.h) over every BVH in ../shared/datasets:
// whole runs (discovery, one solve per skeleton, apply, measure, atomic writes, report)
// repeated into a fresh temporary folder until about S seconds (default 60) have passed.
// Prints clips per second and bone-frames per second (frames x cfg lines, summed over the
// clips that succeeded).
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <random>
#include <string>
#include <thread>

#include "tools/app/batch.h"
#include "tools/bench/bench.h"

namespace bvhfit::bench {
namespace fs = std::filesystem;

namespace {

// ../shared/datasets seen from the working directory, else from the executable
// (build*/bin/bvhfit-bench -> the project root's sibling).
std::string FindDatasets() {
  if (const char* env = std::getenv("BVHFIT_SHARED_DATASETS")) return env;
  std::vector<fs::path> candidates = {"../shared/datasets", "../../shared/datasets"};
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) candidates.push_back(exe.parent_path() / "../../../shared/datasets");
  for (const fs::path& p : candidates) {
    if (fs::is_directory(p / "bvh", ec)) return fs::weakly_canonical(p, ec).string();
  }
  return "";
}

}  // namespace

int BenchBatch(const Args& args) {
  double seconds = 60.0;
  int jobs = 0;
  std::string target, format, datasets;
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    const bool has_value = i + 1 < args.size();
    if (a == "--seconds" && has_value) {
      seconds = std::atof(args[++i].c_str());
    } else if (a == "--jobs" && has_value) {
      jobs = std::atoi(args[++i].c_str());
    } else if (a == "--target" && has_value) {
      target = args[++i];
    } else if (a == "--format" && has_value) {
      format = args[++i];
    } else if (a == "--datasets" && has_value) {
      datasets = args[++i];
    } else {
      std::fprintf(stderr,
                   "usage: bvhfit-bench batch [--seconds S] [--jobs N] [--target RIG] [--format glb|bvh] "
                   "[--datasets DIR]\n");
      return 2;
    }
  }
  if (datasets.empty()) datasets = FindDatasets();
  if (datasets.empty()) {
    std::fprintf(stderr, "bvhfit-bench batch: ../shared/datasets not found (use --datasets DIR)\n");
    return 2;
  }
  if (target.empty()) target = datasets + "/gltf/quaternius_cc0/RobotExpressive_robot.glb";

  std::random_device rd;
  const fs::path scratch = fs::temp_directory_path() / ("bvhfit_bench_batch_" + std::to_string(rd()));
  app::BatchOptions options;
  options.inputs = {datasets + "/bvh"};
  options.targets = {target};
  options.format = format;
  options.driver.jobs = jobs;
  options.driver.progress = app::ProgressStyle::kQuiet;

  int rounds = 0, clips = 0, failed = 0;
  double bone_frames = 0.0, busy_s = 0.0;
  const auto start = std::chrono::steady_clock::now();
  while (rounds == 0 || busy_s < seconds) {
    options.output_dir = (scratch / std::to_string(rounds)).string();
    app::BatchReport report;
    const auto round_start = std::chrono::steady_clock::now();
    if (Status s = app::RunBatch(options, &report); !s) {
      std::fprintf(stderr, "bvhfit-bench batch: %s\n", s.message().c_str());
      std::error_code ec;
      fs::remove_all(scratch, ec);
      return 2;
    }
    busy_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - round_start).count();
    for (const app::ClipReport& c : report.clips) {
      ++clips;
      if (c.status == "ok") {
        bone_frames += static_cast<double>(c.frames) * c.bones;
      } else {
        ++failed;
        if (rounds == 0) std::fprintf(stderr, "  failed: %s: %s\n", c.input.c_str(), c.error.c_str());
      }
    }
    ++rounds;
    std::error_code ec;
    fs::remove_all(options.output_dir, ec);  // keep the scratch disk use to one round
  }
  const double wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::error_code ec;
  fs::remove_all(scratch, ec);
  const unsigned cores = std::thread::hardware_concurrency();
  std::printf("batch: %d rounds x %d clips of %s onto %s (%s), jobs %d of %u cores\n", rounds, clips / rounds,
              (datasets + "/bvh").c_str(), fs::path(target).filename().c_str(),
              format.empty() ? "default format" : format.c_str(), jobs > 0 ? jobs : static_cast<int>(cores), cores);
  std::printf("batch: %.1f s: %.2f clips/s, %.3g bone-frames/s (%d of %d clip runs failed)\n", wall_s,
              clips / busy_s, bone_frames / busy_s, failed, clips);
  return 0;
}

}  // namespace bvhfit::bench
