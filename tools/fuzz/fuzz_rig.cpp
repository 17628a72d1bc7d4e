// libFuzzer target: LoadRig on arbitrary bytes as a glTF (.gltf JSON) or GLB file.
// LoadRig takes a path (tinygltf resolves external buffer URIs relative to it), so each
// input is written to a private file in /dev/shm, which is memory, not disk. Inputs
// starting with the GLB magic "glTF" go through the .glb path, the rest through .gltf.
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>

#include "src/rig.h"

namespace fuzz_rig_internal {

inline std::string& Dir() {
  static std::string dir;
  return dir;
}

inline void RemoveDir() {
  std::remove((Dir() + "/in.gltf").c_str());
  std::remove((Dir() + "/in.glb").c_str());
  ::rmdir(Dir().c_str());
}

// A private folder in /dev/shm, made on first use and removed at exit.
inline const std::string& InputDir() {
  if (Dir().empty()) {
    char dir_template[] = "/dev/shm/bvhfit_fuzz_rig_XXXXXX";
    if (!::mkdtemp(dir_template)) std::abort();
    Dir() = dir_template;
    std::atexit(RemoveDir);
  }
  return Dir();
}

}  // namespace fuzz_rig_internal

// tests/badinput_regressions_test.cpp includes this file with BVHFIT_FUZZ_ENTRY renamed to
// replay every kept crash input through exactly these checks.
#ifndef BVHFIT_FUZZ_ENTRY
#define BVHFIT_FUZZ_ENTRY LLVMFuzzerTestOneInput
#endif

extern "C" int BVHFIT_FUZZ_ENTRY(const std::uint8_t* data, std::size_t size) {
  using namespace bvhfit;
  const bool glb = size >= 4 && std::memcmp(data, "glTF", 4) == 0;
  const std::string path = fuzz_rig_internal::InputDir() + (glb ? "/in.glb" : "/in.gltf");
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (!f) std::abort();
  if (size > 0 && std::fwrite(data, 1, size, f) != size) std::abort();
  std::fclose(f);

  for (const RestSource rest : {RestSource::kBind, RestSource::kNode}) {
    RigLoadOptions options;
    options.rest = rest;
    Rig rig;
    const Status status = LoadRig(path, options, &rig);
    if (!status.ok()) {
      if (status.message().empty()) std::abort();
      break;  // the other rest source fails the same way almost always
    }
    const Skeleton& s = rig.skeleton;
    if (static_cast<int>(s.parents.size()) != s.size() || static_cast<int>(s.rest_local.size()) != s.size()) {
      std::abort();
    }
    for (int j = 0; j < s.size(); ++j) {
      if (s.parents[j] != kNoParent && (s.parents[j] < 0 || s.parents[j] >= j)) std::abort();
      // A loaded rig never carries inf/NaN: every later stage would turn it into garbage.
      if (!s.rest_local[j].translation.allFinite() || !s.rest_local[j].rotation.coeffs().allFinite()) std::abort();
    }
    if (!rig.gltf_node.empty() && static_cast<int>(rig.gltf_node.size()) != s.size()) std::abort();
    (void)RestWorld(s);
  }
  std::remove(path.c_str());
  return 0;
}
