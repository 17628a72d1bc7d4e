// bvhfit-bench SECTION [args]: SECTION is parse, solve, batch, render, retarget, apply, api or all.
#include <cstdio>
#include <cstring>

#include "tools/bench/bench.h"

int main(int argc, char** argv) {
  using namespace bvhfit::bench;
  if (argc < 2) {
    std::fprintf(stderr, "usage: bvhfit-bench parse|solve|batch|render|retarget|apply|api|all [args]\n");
    return 2;
  }
  const Args args(argv + 2, argv + argc);
  const char* section = argv[1];
  if (!std::strcmp(section, "parse")) return BenchParse(args);
  if (!std::strcmp(section, "solve")) return BenchSolve(args);
  if (!std::strcmp(section, "batch")) return BenchBatch(args);
  if (!std::strcmp(section, "render")) return BenchRender(args);
  if (!std::strcmp(section, "retarget")) return BenchRetarget(args);
  if (!std::strcmp(section, "apply")) return BenchApply(args);
  if (!std::strcmp(section, "api")) return BenchApi(args);
  if (!std::strcmp(section, "all")) {
    int rc = BenchParse(args);
    rc |= BenchSolve(args);
    rc |= BenchBatch(args);
    rc |= BenchRender(args);
    rc |= BenchRetarget(args);
    rc |= BenchApply(args);
    rc |= BenchApi(args);
    return rc;
  }
  std::fprintf(stderr, "bvhfit-bench: unknown section '%s' (parse, solve, batch, render, retarget, apply, api, all)\n", section);
  return 2;
}
