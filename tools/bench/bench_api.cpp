// bvhfit-bench api [SOURCE.bvh TARGET]: applying a solved cfg to every frame, in frames
// per second (best of several runs): ApplyCfg with the options `apply` chooses by default
// (ChooseApplyOptions: the floor lift and the feet kept above the floor) and, for
// reference, with the plain scaled root (--floor none), the public API's
// ApplyFrames into a caller-owned array (include/bvhfit/bvhfit.h), and, when the Python
// module is built (build/python), bvhfit.apply from Python (tools/python/bench_apply.py),
// with its ratio to ApplyCfg (goal: at least 0.8). Default: CMU 01_01 (2752 frames) onto
// RobotExpressive.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include "bvhfit/bvhfit.h"
#include "cfg/apply.h"
#include "tools/app/app_apply.h"
#include "tools/app/app_solve.h"
#include "tools/bench/bench.h"

namespace bvhfit::bench {
namespace {

constexpr int kRepeats = 7;

template <typename F>
double BestSeconds(F&& run) {
  double best = 1e300;
  for (int i = 0; i < kRepeats; ++i) {
    const auto start = std::chrono::steady_clock::now();
    if (!run()) return -1.0;
    best = std::min(best, std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
  }
  return best;
}

struct PythonRates {
  double frames_per_s = -1.0;        // plan.apply: the frames alone
  double whole_frames_per_s = -1.0;  // bvhfit.apply: prepare_apply + frames
};

// What tools/python/bench_apply.py prints; -1 (with the reason on stderr) when it did not run.
PythonRates PythonFramesPerSecond(const std::string& source, const std::string& target) {
  namespace fs = std::filesystem;
  const fs::path build = fs::path(SiblingBinary("bvhfit")).parent_path().parent_path();
  const fs::path script = fs::path(BVHFIT_SOURCE_DIR) / "tools/python/bench_apply.py";
  bool have_module = false;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(build / "python", ec)) {
    if (e.path().filename().string().rfind("bvhfit", 0) == 0 && e.path().extension() == ".so") have_module = true;
  }
  if (!have_module) {
    std::fprintf(stderr, "apply: Python not measured: no module in %s/python (pybind11 not found?)\n",
                 build.c_str());
    return {};
  }
  const char* python = std::getenv("BVHFIT_PYTHON");
  const std::string interpreter = python ? python : fs::exists("/usr/bin/python3") ? "/usr/bin/python3" : "python3";
  const std::string command = "PYTHONPATH='" + (build / "python").string() + "' '" + interpreter + "' '" +
                              script.string() + "' '" + source + "' '" + target + "'";
  FILE* pipe = popen(command.c_str(), "r");
  if (!pipe) return {};
  std::string out;
  char buffer[512];
  while (std::fgets(buffer, sizeof buffer, pipe)) out += buffer;
  const int rc = pclose(pipe);
  std::fputs(out.c_str(), stdout);
  const size_t at = out.find(" frames_per_s ");
  const size_t whole_at = out.find(" whole_frames_per_s ");
  if (rc != 0 || at == std::string::npos || whole_at == std::string::npos) {
    std::fprintf(stderr, "apply: Python not measured: %s failed\n", script.c_str());
    return {};
  }
  PythonRates rates;
  rates.frames_per_s = std::atof(out.c_str() + at + 14);
  rates.whole_frames_per_s = std::atof(out.c_str() + whole_at + 20);
  return rates;
}

}  // namespace

int BenchApi(const Args& args) {
  std::string source = SharedDatasetsDir() + "/bvh/assimp_cmu/01_01.bvh";
  std::string target = SharedDatasetsDir() + "/gltf/quaternius_cc0/RobotExpressive_robot.glb";
  if (args.size() == 2) {
    source = args[0];
    target = args[1];
  } else if (!args.empty()) {
    std::fprintf(stderr, "usage: bvhfit-bench api [SOURCE.bvh TARGET]\n");
    return 2;
  }
  namespace api = bvhfit::api;
  api::Source src;
  api::Rig rig;
  api::Mapping mapping;
  api::Solution solution;
  api::ApplyPlan plan;
  for (const api::Status& s : {api::LoadSource(source, {}, &src), api::LoadRig(target, {}, &rig)}) {
    if (!s) {
      std::fprintf(stderr, "bvhfit-bench api: %s\n", s.message.c_str());
      return 2;
    }
  }
  if (api::Status s = api::Map(src, rig, {}, &mapping); !s) return std::fprintf(stderr, "%s\n", s.message.c_str()), 2;
  if (api::Status s = api::Solve(src, rig, mapping, {}, &solution); !s) {
    return std::fprintf(stderr, "%s\n", s.message.c_str()), 2;
  }
  if (api::Status s = api::PrepareApply(src, rig, solution.cfg, {}, &plan); !s) {
    return std::fprintf(stderr, "%s\n", s.message.c_str()), 2;
  }
  // The same inputs through the library, as `apply` holds them.
  app::SolveArgs solve_args;
  solve_args.source = source;
  solve_args.target = target;
  app::SolvedPair solved;
  if (Status s = app::LoadAndSolve(solve_args, &solved); !s) return std::fprintf(stderr, "%s\n", s.message().c_str()), 2;
  ApplyOptions plain;  // --floor none
  plain.target_from_source_axes = solved.options.target_from_source_axes;
  plain.scale = solved.options.scale;
  ApplyOptions options;  // as `apply` chooses them by default, and as PrepareApply does
  app::ApplyArgs apply_args;
  apply_args.source = source;
  apply_args.target = target;
  if (Status s = app::ChooseApplyOptions(apply_args, solved.source, solved.rig, solved.cfg, &options); !s) {
    return std::fprintf(stderr, "%s\n", s.message().c_str()), 2;
  }

  const std::int64_t frames = plan.num_frames();
  const double plain_s = BestSeconds([&] {
    TargetMotion motion;
    return ApplyCfg(solved.source, solved.rig, solved.cfg, plain, &motion).ok();
  });
  const double cpp_s = BestSeconds([&] {
    TargetMotion motion;
    return ApplyCfg(solved.source, solved.rig, solved.cfg, options, &motion).ok();
  });
  std::vector<double> rotations(static_cast<size_t>(frames) * plan.num_nodes() * 4);
  std::vector<double> translations(static_cast<size_t>(frames) * plan.num_nodes() * 3);
  const double api_s = BestSeconds([&] {
    return api::ApplyFrames(plan, 0, frames, rotations.data(), translations.data()).ok();
  });
  const double prepared_s = BestSeconds([&] {  // what bvhfit.apply does: prepare, then every frame
    api::ApplyPlan p;
    return api::PrepareApply(src, rig, solution.cfg, {}, &p).ok() &&
           api::ApplyFrames(p, 0, frames, rotations.data(), translations.data()).ok();
  });
  if (plain_s <= 0 || cpp_s <= 0 || api_s <= 0 || prepared_s <= 0) return 2;
  const double cpp_fps = frames / cpp_s, api_fps = frames / api_s;
  std::printf("apply: %s (%lld frames) onto %s (%d nodes), best of %d\n", source.c_str(),
              static_cast<long long>(frames), target.c_str(), plan.num_nodes(), kRepeats);
  std::printf("  C++ ApplyCfg, --floor none:   %10.1f frames/s (%.3f ms)\n", frames / plain_s, plain_s * 1e3);
  std::printf("  C++ ApplyCfg, apply's default (floor source): %10.1f frames/s (%.3f ms)\n", cpp_fps, cpp_s * 1e3);
  std::printf("  C++ api ApplyFrames: %10.1f frames/s (%.3f ms), %.2fx ApplyCfg\n", api_fps, api_s * 1e3,
              api_fps / cpp_fps);
  const double prepared_fps = frames / prepared_s;
  std::printf("  C++ api PrepareApply + ApplyFrames: %10.1f frames/s (%.3f ms)\n", prepared_fps, prepared_s * 1e3);
  const PythonRates py = PythonFramesPerSecond(source, target);
  if (py.frames_per_s > 0) {
    std::printf("  Python plan.apply:   %10.1f frames/s, %.2fx ApplyCfg (goal >= 0.80)\n", py.frames_per_s,
                py.frames_per_s / cpp_fps);
    std::printf("  Python bvhfit.apply: %10.1f frames/s, %.2fx C++ PrepareApply + ApplyFrames (goal >= 0.80)\n",
                py.whole_frames_per_s, py.whole_frames_per_s / prepared_fps);
  } else {
    std::printf("  Python: not measured (see above)\n");
  }
  return 0;
}

}  // namespace bvhfit::bench
