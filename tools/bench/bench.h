// bvhfit-bench sections. Each lives in its own tools/bench/bench_*.cpp. Numbers are
// reported as ratios against a peer measured in the same run where a peer exists.
#pragma once

#include <string>
#include <vector>

namespace bvhfit::bench {

using Args = std::vector<std::string>;  // the arguments after the section name

int BenchParse(const Args& args);   // BVH parse MB/s: bvhfit vs Assimp     (bench_parse.cpp)
int BenchSolve(const Args& args);   // solve time per pair, retarget bone-frames/s (bench_solve.cpp)
int BenchBatch(const Args& args);   // batch clips/s and bone-frames/s      (bench_batch.cpp)

}  // namespace bvhfit::bench
