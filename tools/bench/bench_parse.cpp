// bvhfit-bench parse [FILE] [--mb 30] [--reps 3]: BVH parse throughput, bvhfit versus
// Assimp's BVH importer on the same bytes in the same run (best of --reps each). FILE's
// frame lines are repeated until the temp file holds about --mb megabytes.
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include <assimp/Importer.hpp>
#include <assimp/scene.h>
#include <fmt/format.h>

#include "src/bvh.h"
#include "src/io.h"
#include "tools/bench/bench.h"

namespace bvhfit::bench {
namespace {

using Clock = std::chrono::steady_clock;

double Seconds(Clock::time_point a, Clock::time_point b) { return std::chrono::duration<double>(b - a).count(); }

// Process CPU seconds: the figure that survives a shared, loaded machine (both parsers are
// single-threaded, so CPU time is their work; wall time is printed too).
double CpuSeconds() {
  timespec t;
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

// The header with a corrected "Frames:" line, then the frame lines again and again.
Status MakeRepeatedFile(const std::string& source, double megabytes, const std::string& out_path,
                        std::int64_t* frames, std::size_t* bytes) {
  std::string text;
  if (Status s = ReadFileToString(source, &text); !s) return s;
  const size_t motion = text.find("MOTION");
  const size_t frame_time = text.find("Frame Time:", motion);
  if (motion == std::string::npos || frame_time == std::string::npos) {
    return Status::Error(fmt::format("{}: expected a MOTION section", source));
  }
  const size_t data = text.find('\n', frame_time) + 1;
  const std::string frame_time_line = text.substr(frame_time, data - frame_time);
  std::string body = text.substr(data);
  if (!body.empty() && body.back() != '\n') body += '\n';
  const std::int64_t lines = std::count(body.begin(), body.end(), '\n');
  const auto target = static_cast<std::size_t>(megabytes * 1e6);
  const std::int64_t copies = std::max<std::int64_t>(1, static_cast<std::int64_t>(target / std::max<size_t>(1, body.size())) + 1);
  *frames = copies * lines;
  std::string head = text.substr(0, motion) + fmt::format("MOTION\nFrames: {}\n", *frames) + frame_time_line;
  AtomicFile file;
  if (Status s = file.Open(out_path); !s) return s;
  std::fwrite(head.data(), 1, head.size(), file.stream());
  for (std::int64_t i = 0; i < copies; ++i) std::fwrite(body.data(), 1, body.size(), file.stream());
  *bytes = head.size() + static_cast<size_t>(copies) * body.size();
  return file.Commit();
}

// ../shared/datasets beside the project: $BVHFIT_SHARED_DATASETS, else found from the
// working folder (the project root) or from the binary (build/bin/bvhfit-bench).
}  // namespace

std::string SharedDatasetsDir() {
  if (const char* env = std::getenv("BVHFIT_SHARED_DATASETS")) return env;
  namespace fs = std::filesystem;
  std::error_code ec;
  std::vector<fs::path> candidates = {fs::path("../shared/datasets")};
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) candidates.push_back(exe.parent_path() / "../../../shared/datasets");
  for (const fs::path& c : candidates) {
    if (fs::exists(c / "bvh", ec)) return fs::weakly_canonical(c, ec).string();
  }
  return "../shared/datasets";
}

int BenchParse(const Args& args) {
  std::string source = SharedDatasetsDir() + "/bvh/assimp_cmu/01_03.bvh";
  double megabytes = 30.0;
  int reps = 3;
  for (size_t i = 0; i < args.size(); ++i) {
    if (args[i] == "--mb" && i + 1 < args.size()) {
      megabytes = std::atof(args[++i].c_str());
    } else if (args[i] == "--reps" && i + 1 < args.size()) {
      reps = std::max(1, std::atoi(args[++i].c_str()));
    } else if (!args[i].empty() && args[i][0] != '-') {
      source = args[i];
    } else {
      std::fprintf(stderr, "usage: bvhfit-bench parse [FILE] [--mb 30] [--reps 3]\n");
      return 2;
    }
  }
  char dir_template[] = "/tmp/bvhfit_bench_parseXXXXXX";
  if (!::mkdtemp(dir_template)) {
    std::fprintf(stderr, "bvhfit-bench parse: cannot create a temp folder\n");
    return 2;
  }
  const std::string path = std::string(dir_template) + "/repeated.bvh";
  std::int64_t frames = 0;
  std::size_t bytes = 0;
  if (Status s = MakeRepeatedFile(source, megabytes, path, &frames, &bytes); !s) {
    std::fprintf(stderr, "bvhfit-bench parse: %s\n", s.message().c_str());
    ::rmdir(dir_template);
    return 2;
  }
  const double mb = static_cast<double>(bytes) / 1e6;
  std::printf("parse: %s repeated to %.1f MB (%lld frames), best of %d, file read included\n", source.c_str(), mb,
              static_cast<long long>(frames), reps);

  // The whole command, as a user waits for it: `bvhfit info` against `assimp info`
  // (Debian's assimp-utils), process start, file read and every line validated included.
  // Measured first: a forked child's peak RSS includes what this process holds at fork.
  const ProcessRun info = BestOf(reps, {SiblingBinary("bvhfit"), "info", path});
  const std::string assimp_cli = FindOnPath("assimp");
  const ProcessRun assimp_info = assimp_cli.empty() ? ProcessRun() : BestOf(reps, {assimp_cli, "info", path});
  double best_bvhfit = 1e300, cpu_bvhfit = 1e300;
  std::int64_t bvhfit_frames = 0;
  for (int r = 0; r < reps; ++r) {
    RawBvh bvh;
    const double c0 = CpuSeconds();
    const auto t0 = Clock::now();
    const Status s = ReadBvhFile(path, BvhReadOptions(), &bvh);
    const auto t1 = Clock::now();
    cpu_bvhfit = std::min(cpu_bvhfit, CpuSeconds() - c0);
    if (!s) {
      std::fprintf(stderr, "bvhfit-bench parse: %s\n", s.message().c_str());
      std::remove(path.c_str());
      ::rmdir(dir_template);
      return 2;
    }
    bvhfit_frames = bvh.num_frames;
    best_bvhfit = std::min(best_bvhfit, Seconds(t0, t1));
  }

  double best_assimp = 1e300, cpu_assimp = 1e300;
  unsigned assimp_frames = 0;
  for (int r = 0; r < reps; ++r) {
    Assimp::Importer importer;
    const double c0 = CpuSeconds();
    const auto t0 = Clock::now();
    const aiScene* scene = importer.ReadFile(path, 0);
    const auto t1 = Clock::now();
    cpu_assimp = std::min(cpu_assimp, CpuSeconds() - c0);
    if (!scene) {
      std::fprintf(stderr, "bvhfit-bench parse: Assimp failed: %s\n", importer.GetErrorString());
      std::remove(path.c_str());
      ::rmdir(dir_template);
      return 2;
    }
    if (scene->mNumAnimations > 0 && scene->mAnimations[0]->mNumChannels > 0) {
      assimp_frames = scene->mAnimations[0]->mChannels[0]->mNumRotationKeys;
    }
    best_assimp = std::min(best_assimp, Seconds(t0, t1));
  }
  std::remove(path.c_str());
  ::rmdir(dir_template);

  std::printf("  whole command: bvhfit info %.3f s CPU, %.3f s wall, peak RSS %.2fx the file (goal <= 1.1x)%s\n",
              info.cpu_s, info.wall_s, info.peak_rss_bytes / static_cast<double>(bytes),
              info.exit_code == 0 ? "" : " [FAILED]");
  if (assimp_cli.empty()) {
    std::printf("  whole command: assimp info not measured: no `assimp` on PATH (Debian package assimp-utils)\n");
  } else {
    std::printf("  whole command: assimp info %.3f s CPU, %.3f s wall%s\n", assimp_info.cpu_s, assimp_info.wall_s,
                assimp_info.exit_code == 0 ? "" : " [FAILED]");
    std::printf("  whole command ratio %.1fx CPU, %.1fx wall (goal >= 5x, aim 15x)\n", assimp_info.cpu_s / info.cpu_s,
                assimp_info.wall_s / info.wall_s);
  }

  const double bvhfit_mbs = mb / cpu_bvhfit, assimp_mbs = mb / cpu_assimp;
  std::printf("  bvhfit  %8.1f MB/s CPU  (%.3f s CPU, %.3f s wall = %.1f MB/s, %lld frames)\n", bvhfit_mbs,
              cpu_bvhfit, best_bvhfit, mb / best_bvhfit, static_cast<long long>(bvhfit_frames));
  std::printf("  assimp  %8.1f MB/s CPU  (%.3f s CPU, %.3f s wall = %.1f MB/s, %u frames)\n", assimp_mbs, cpu_assimp,
              best_assimp, mb / best_assimp, assimp_frames);
  std::printf("  ratio   %8.1fx CPU, %.1fx wall (goal >= 5x)\n", bvhfit_mbs / assimp_mbs, best_assimp / best_bvhfit);
  if (bvhfit_frames != frames) {
    std::fprintf(stderr, "bvhfit-bench parse: bvhfit read %lld frames, expected %lld\n",
                 static_cast<long long>(bvhfit_frames), static_cast<long long>(frames));
    return 1;
  }
  return 0;
}

}  // namespace bvhfit::bench
