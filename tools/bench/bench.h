// bvhfit-bench sections. Each lives in its own tools/bench/bench_*.cpp. Numbers are
// reported as ratios against a peer measured in the same run where a peer exists.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

namespace bvhfit::app {
struct SolvedPair;
}

namespace bvhfit::bench {

using Args = std::vector<std::string>;  // the arguments after the section name

int BenchParse(const Args& args);   // BVH parse MB/s: bvhfit vs Assimp     (bench_parse.cpp)
int BenchSolve(const Args& args);   // solve time per pair, retarget bone-frames/s (bench_solve.cpp)
int BenchBatch(const Args& args);   // batch clips/s and bone-frames/s      (bench_batch.cpp)
int BenchRender(const Args& args);  // render --mesh ms per frame           (bench_render.cpp)
int BenchRetarget(const Args& args);  // whole `retarget` and its phases vs three.js (bench_retarget.cpp)
int BenchApply(const Args& args);   // apply bone-frames/s per core          (bench_apply.cpp)
int BenchApi(const Args& args);     // apply frames/s: C++, API, Python      (bench_api.cpp)

// "load average 1.23 2.34 3.45 (1, 5, 15 min)" from /proc/loadavg, for every figure.
std::string LoadAverage();

// ../shared/datasets beside the project ($BVHFIT_SHARED_DATASETS overrides).
std::string SharedDatasetsDir();

// A whole command as a user waits for it: wall and CPU seconds (user + system) and peak
// RSS of a child process, from wait4's rusage (bench_process.cpp).
struct ProcessRun {
  int exit_code = -1;  // -1: could not start, or killed by a signal
  double wall_s = 0.0;
  double cpu_s = 0.0;
  double peak_rss_bytes = 0.0;
};
ProcessRun RunProcess(const std::vector<std::string>& argv);
// The best (least CPU) of `reps` runs.
ProcessRun BestOf(int reps, const std::vector<std::string>& argv);
// A sibling executable of this binary (build/bin/NAME).
std::string SiblingBinary(const std::string& name);
// NAME when it is on PATH, else "".
std::string FindOnPath(const std::string& name);

// The peer of retarget and batch: three.js in Node (tools/bench/three_retarget.mjs:
// BVHLoader + GLTFLoader parse `source` and `target`, then SkeletonUtils.retargetClip over
// the clip with the mapping bvhfit found in `solved`), Node's start-up excluded, best of
// `reps` (bench_retarget.cpp). False with the reason when it cannot run here (no node, no
// build/node_modules-three).
bool ThreeRetarget(const std::string& source, const std::string& target, const app::SolvedPair& solved, int reps,
                   const std::filesystem::path& scratch, double* parse_s, double* retarget_s, std::string* why);

}  // namespace bvhfit::bench
