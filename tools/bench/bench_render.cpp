// bvhfit-bench render [--reps 5]: `render --mesh` cost per 640x480 frame (CPU skinning +
// flat-shaded Cairo fill) on every skinned shared glTF rig, and per 10k triangles (the
// goal: at most 50 ms per frame of a 10k-triangle mesh on one core). The peer is the same
// frame drawn as sticks, measured in the same run.
#include <time.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>
#include <vector>

#include "src/rig.h"
#include "src/skeleton.h"
#include "tools/bench/bench.h"
#include "tools/render/mesh.h"
#include "tools/render/render.h"

namespace bvhfit::bench {
namespace {

double CpuNow() {
  timespec t;
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

// CPU seconds per frame of a one-track scene of `frames` slightly different poses.
double SecondsPerFrame(const Rig& rig, const std::shared_ptr<const render::SkinnedMesh>& mesh, int frames, int reps) {
  render::Scene scene;
  render::Track track;
  track.label = "bench";
  track.skeleton = rig.skeleton;
  track.mesh = mesh;
  const std::vector<Transform> rest = RestWorld(rig.skeleton);
  for (int f = 0; f < frames; ++f) {
    std::vector<Transform> pose = rest;
    const Transform turn{RotY(0.1 * f), Vec3::Zero()};
    for (Transform& t : pose) t = turn * t;
    track.world_from_joint.push_back(pose);
    scene.frame_numbers.push_back(f);
  }
  scene.tracks.push_back(track);
  render::RenderOptions options;
  options.width_px = 640 * frames;
  options.height_px = 480;
  double best = 1e300;
  for (int r = 0; r < reps; ++r) {
    std::string png;
    const double c0 = CpuNow();
    if (!render::RenderPngToBytes(scene, options, &png).ok()) return -1;
    best = std::min(best, CpuNow() - c0);
  }
  return best / frames;
}

}  // namespace

int BenchRender(const Args& args) {
  int reps = 5;
  for (size_t i = 0; i < args.size(); ++i) {
    if (args[i] == "--reps" && i + 1 < args.size()) reps = std::max(1, std::atoi(args[++i].c_str()));
  }
  const std::string data = SharedDatasetsDir();
  std::printf("render --mesh: CPU ms per 640x480 frame (skinning + flat-shaded fill + PNG), best of %d; peer: the same "
              "frame as sticks\n", reps);
  int failures = 0;
  for (const char* path : {"gltf/quaternius_cc0/RobotExpressive_robot.glb", "gltf/quaternius_cc0/Wizard.glb",
                           "gltf/raylib_cc0/girl.glb", "gltf/khronos_cesium/CesiumMan_embedded.gltf",
                           "gltf/khronos_cesium/RiggedFigure.glb"}) {
    Rig rig;
    auto mesh = std::make_shared<render::SkinnedMesh>();
    if (!LoadRig(data + "/" + path, RigLoadOptions(), &rig).ok() || !render::LoadSkinnedMesh(rig, mesh.get()).ok()) {
      std::printf("  %-48s not measured: the rig or its mesh did not load\n", path);
      ++failures;
      continue;
    }
    const double with_mesh = SecondsPerFrame(rig, mesh, 4, reps);
    const double sticks = SecondsPerFrame(rig, nullptr, 4, reps);
    const double triangles = static_cast<double>(mesh->triangles.size());
    std::printf("  %-46s %6.0f triangles  mesh %6.2f ms/frame  sticks %5.2f ms/frame  ratio %.2fx\n", path, triangles,
                1e3 * with_mesh, 1e3 * sticks, with_mesh / sticks);
    if (path == std::string("gltf/khronos_cesium/CesiumMan_embedded.gltf")) {
      // The goal's case: the same mesh with its triangles drawn again until there are 10k.
      auto big = std::make_shared<render::SkinnedMesh>(*mesh);
      while (big->triangles.size() < 10000) {
        big->triangles.push_back(mesh->triangles[big->triangles.size() % mesh->triangles.size()]);
        big->triangle_rgb.push_back(mesh->triangle_rgb[big->triangle_rgb.size() % mesh->triangle_rgb.size()]);
      }
      const double ten_k = SecondsPerFrame(rig, big, 4, reps);
      std::printf("  %-46s %6zu triangles  mesh %6.2f ms/frame  (goal <= 50 ms)\n", "CesiumMan, triangles repeated to 10k",
                  big->triangles.size(), 1e3 * ten_k);
    }
  }
  return failures ? 1 : 0;
}

}  // namespace bvhfit::bench
