// libFuzzer target: the checks that run on a glTF/GLB file before tinygltf sees it
// (src/gltf_check.h): the GLB container, the JSON nesting scanner, the JSON checks and
// the uri rules. Inputs starting with the GLB magic "glTF" are split as a GLB first, the
// rest are taken as .gltf text. No file is read or written, so this runs far faster
// than the rig target and reaches deep into the checks.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <string>
#include <string_view>

#include "src/gltf_check.h"

// tests/badinput_regressions_test.cpp includes this file with BVHFIT_FUZZ_ENTRY renamed to
// replay every kept crash input through exactly these checks.
#ifndef BVHFIT_FUZZ_ENTRY
#define BVHFIT_FUZZ_ENTRY LLVMFuzzerTestOneInput
#endif

extern "C" int BVHFIT_FUZZ_ENTRY(const std::uint8_t* data, std::size_t size) {
  using namespace bvhfit;
  const std::string_view bytes(reinterpret_cast<const char*>(data), size);
  const bool glb = size >= 4 && std::memcmp(data, "glTF", 4) == 0;
  GlbChunks chunks;
  GltfJsonFacts facts;
  Status status;
  if (glb) {
    status = SplitGlb("fuzz.glb", bytes, &chunks);
    if (status.ok()) {
      // The chunks are views inside the input.
      if (chunks.json.empty() || chunks.json.data() < bytes.data() ||
          chunks.json.data() + chunks.json.size() > bytes.data() + bytes.size()) {
        std::abort();
      }
      if (chunks.has_bin && (chunks.bin.size() % 4 != 0 || chunks.bin.data() + chunks.bin.size() > bytes.data() + bytes.size())) {
        std::abort();
      }
      status = CheckGltfJson("fuzz.glb", chunks.json, &chunks, &facts);
    }
  } else {
    status = CheckGltfJson("fuzz.gltf", bytes, nullptr, &facts);
  }
  if (!status.ok()) {
    if (status.message().empty()) std::abort();
    return 0;
  }
  // Every uri let through can only name a file below the folder.
  for (const GltfExternalUri& u : facts.external) {
    const std::string& p = u.relative_path;
    if (p.empty() || p[0] == '/' || p.find('\0') != std::string::npos) std::abort();
    if (p == ".." || p.rfind("../", 0) == 0 || p.find("/../") != std::string::npos ||
        (p.size() >= 3 && p.compare(p.size() - 3, 3, "/..") == 0)) {
      std::abort();
    }
  }
  return 0;
}
