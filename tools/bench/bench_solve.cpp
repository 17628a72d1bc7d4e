#include <cstdio>

#include "tools/bench/bench.h"

namespace bvhfit::bench {

int BenchSolve(const Args& args) {
  std::fprintf(stderr, "bvhfit-bench solve: not built yet\n");
  return 2;
}

}  // namespace bvhfit::bench
