// Retargets SOURCE onto TARGET with the installed public API only:
//   bvhfit_consumer SOURCE TARGET OUT.cfg OUT.{bvh,gltf,glb,dsq}
// writes the solved cfg, then applies it as read back (as `solve` then `apply` do), and prints a checksum of the applied frames
// (ApplyFrames into a caller-owned array). Errors: the CLI's message on stderr, exit 2.
#include <cstdio>
#include <vector>

#include <bvhfit/bvhfit.h>

namespace api = bvhfit::api;

int Fail(const api::Status& s) {
  std::fprintf(stderr, "bvhfit: %s\n", s.message.c_str());
  return 2;
}

int main(int argc, char** argv) {
  if (argc != 5) {
    std::fprintf(stderr, "usage: %s SOURCE TARGET OUT.cfg OUT.bvh\n", argv[0]);
    return 2;
  }
  api::Source source;
  api::Rig rig;
  api::Mapping mapping;
  api::Solution solution;
  api::ApplyPlan plan;
  if (api::Status s = api::LoadSource(argv[1], {}, &source); !s) return Fail(s);
  if (api::Status s = api::LoadRig(argv[2], {}, &rig); !s) return Fail(s);
  if (api::Status s = api::Map(source, rig, {}, &mapping); !s) return Fail(s);
  if (api::Status s = api::Solve(source, rig, mapping, {}, &solution); !s) return Fail(s);
  if (api::Status s = api::WriteCfgFile(argv[3], solution.cfg, {argv[1], argv[2]}); !s) return Fail(s);
  api::Cfg cfg;  // read back, as `bvhfit apply --cfg` reads it
  if (api::Status s = api::ReadCfgFile(argv[3], &cfg); !s) return Fail(s);
  if (api::Status s = api::WriteOutput(source, rig, cfg, {}, argv[4]); !s) return Fail(s);
  if (api::Status s = api::PrepareApply(source, rig, cfg, {}, &plan); !s) return Fail(s);
  // One frame at a time into one caller-owned buffer, as an engine would at load time.
  std::vector<double> rotations(static_cast<size_t>(plan.num_nodes()) * 4);
  double sum = 0.0;
  for (std::int64_t f = 0; f < plan.num_frames(); ++f) {
    if (api::Status s = api::ApplyFrames(plan, f, 1, rotations.data(), nullptr); !s) return Fail(s);
    for (double v : rotations) sum += v;
  }
  std::printf("bvhfit %s: %d pairs, %lld frames x %d nodes, rotation sum %.6f\n", api::Version(),
              static_cast<int>(mapping.pairs.size()), static_cast<long long>(plan.num_frames()), plan.num_nodes(),
              sum);
  return 0;
}
