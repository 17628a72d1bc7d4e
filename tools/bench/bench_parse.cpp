#include <cstdio>

#include "tools/bench/bench.h"

namespace bvhfit::bench {

int BenchParse(const Args& args) {
  std::fprintf(stderr, "bvhfit-bench parse: not built yet\n");
  return 2;
}

}  // namespace bvhfit::bench
