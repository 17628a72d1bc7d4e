#include <cstdio>

#include "tools/gen/gen.h"

namespace bvhfit::gen {

int GenWalk(const Args& args) {
  std::fprintf(stderr, "bvhfit-gen walk: not built yet\n");
  return 2;
}

}  // namespace bvhfit::gen
