// bvhfit-bench solve [SOURCE.bvh TARGET]: the time of one solve (mapping excluded) for a
// ~50-joint pair (goal: under 20 ms) and the retarget throughput (ApplyCfg) in
// bone-frames per second (cfg lines x frames / second). Defaults: the CMU Daz-style
// 02_02 clip (43 joints) onto RobotExpressive (44 nodes) from ../shared/datasets.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "cfg/apply.h"
#include "tools/app/app_solve.h"
#include "tools/bench/bench.h"

namespace bvhfit::bench {
namespace {

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

}  // namespace

int BenchSolve(const Args& args) {
  app::SolveArgs solve_args;
  solve_args.source = SharedDatasetsDir() + "/bvh/makehuman_cmu/02_02_cmu_daz.bvh";
  solve_args.target = SharedDatasetsDir() + "/gltf/quaternius_cc0/RobotExpressive_robot.glb";
  solve_args.source_pose = "auto";
  if (args.size() == 2) {
    solve_args.source = args[0];
    solve_args.target = args[1];
  } else if (!args.empty()) {
    std::fprintf(stderr, "usage: bvhfit-bench solve [SOURCE.bvh TARGET]\n");
    return 2;
  }
  app::SolvedPair solved;
  if (Status s = app::LoadAndSolve(solve_args, &solved); !s) {
    std::fprintf(stderr, "bvhfit-bench solve: %s\n", s.message().c_str());
    return 2;
  }

  // Solve: SolveCfg end to end (reference pose, fit with Ceres, closed form, Eulers).
  const int repeats = 30;
  std::vector<double> wall_ms, ceres_ms;
  for (int i = 0; i < repeats; ++i) {
    Cfg cfg;
    SolveReport report;
    const auto start = std::chrono::steady_clock::now();
    if (Status s = SolveCfg(solved.source, solved.rig, solved.mapping, solved.options, &cfg, &report); !s) {
      std::fprintf(stderr, "bvhfit-bench solve: %s\n", s.message().c_str());
      return 2;
    }
    wall_ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count());
    ceres_ms.push_back(report.solve_ms);
  }
  std::printf("solve: %s (%d joints) -> %s (%d nodes), %zu mapped bones, source pose %s\n",
              solve_args.source.c_str(), solved.source.num_joints(), solve_args.target.c_str(),
              solved.rig.skeleton.size(), solved.cfg.lines.size(), solved.report.source_pose_used.c_str());
  std::printf("  SolveCfg median %.3f ms (Ceres part %.3f ms, %d iterations) over %d runs; goal < 20 ms: %s\n",
              Median(wall_ms), Median(ceres_ms), solved.report.iterations, repeats,
              Median(wall_ms) < 20.0 ? "met" : "MISSED");

  // Retarget throughput: ApplyCfg over the whole clip, repeated to about a second.
  ApplyOptions apply;
  apply.target_from_source_axes = solved.options.target_from_source_axes;
  apply.scale = solved.options.scale;
  double seconds = 0.0;
  long long bone_frames = 0;
  int runs = 0;
  while (seconds < 1.0 && runs < 1000) {
    TargetMotion motion;
    const auto start = std::chrono::steady_clock::now();
    if (Status s = ApplyCfg(solved.source, solved.rig, solved.cfg, apply, &motion); !s) {
      std::fprintf(stderr, "bvhfit-bench solve: %s\n", s.message().c_str());
      return 2;
    }
    seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    bone_frames += static_cast<long long>(solved.cfg.lines.size()) * solved.source.num_frames;
    ++runs;
  }
  std::printf("  retarget (ApplyCfg): %lld frames x %zu bones, %d runs: %.3g bone-frames/s (%.3g frames/s)\n",
              static_cast<long long>(solved.source.num_frames), solved.cfg.lines.size(), runs, bone_frames / seconds,
              bone_frames / seconds / std::max<size_t>(1, solved.cfg.lines.size()));
  return 0;
}

}  // namespace bvhfit::bench
