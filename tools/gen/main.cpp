// bvhfit-gen walk|rig|vrm [args]
#include <cstdio>
#include <string>

#include "tools/gen/gen.h"

int main(int argc, char** argv) {
  using namespace bvhfit::gen;
  struct Generator {
    const char* name;
    int (*run)(const Args&);
  };
  constexpr Generator kGenerators[] = {{"walk", GenWalk}, {"rig", GenRig}, {"vrm", GenVrm}};
  const std::string name = argc >= 2 ? argv[1] : "";
  for (const Generator& g : kGenerators) {
    if (name == g.name) return g.run(Args(argv + 2, argv + argc));
  }
  if (argc < 2) {
    std::fprintf(stderr, "usage: bvhfit-gen walk|rig|vrm [-o OUT] [args]\n");
  } else {
    std::fprintf(stderr, "bvhfit-gen: unknown generator '%s' (walk, rig, vrm)\n", argv[1]);
  }
  return 2;
}
