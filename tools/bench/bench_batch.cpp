#include <cstdio>

#include "tools/bench/bench.h"

namespace bvhfit::bench {

int BenchBatch(const Args& args) {
  std::fprintf(stderr, "bvhfit-bench batch: not built yet\n");
  return 2;
}

}  // namespace bvhfit::bench
