// bvhfit-gen walk|rig|vrm [args]
#include <cstdio>
#include <cstring>

#include "tools/gen/gen.h"

int main(int argc, char** argv) {
  using namespace bvhfit::gen;
  if (argc < 2) {
    std::fprintf(stderr, "usage: bvhfit-gen walk|rig|vrm [-o OUT] [args]\n");
    return 2;
  }
  const Args args(argv + 2, argv + argc);
  if (!std::strcmp(argv[1], "walk")) return GenWalk(args);
  if (!std::strcmp(argv[1], "rig")) return GenRig(args);
  if (!std::strcmp(argv[1], "vrm")) return GenVrm(args);
  std::fprintf(stderr, "bvhfit-gen: unknown generator '%s' (walk, rig, vrm)\n", argv[1]);
  return 2;
}
