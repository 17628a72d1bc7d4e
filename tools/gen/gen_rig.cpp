#include <cstdio>

#include "tools/gen/gen.h"

namespace bvhfit::gen {

int GenRig(const Args& args) {
  std::fprintf(stderr, "bvhfit-gen rig: not built yet\n");
  return 2;
}

}  // namespace bvhfit::gen
