// tinygltf's JSON text of a model as a .glb's JSON chunk holds it, for writers that put a
// model's JSON together from parts (tools/app/output.cpp: a rig's JSON made once, each
// animation's on its own).
//
// Calls into tinygltf stay in src/ (libbvhfit_core): binaries that link Assimp also load
// libdraco, which exports its own, different copy of tinygltf's functions, and a call
// made from a library linked before libtinygltf binds to that copy (the root
// CMakeLists.txt's link_libraries note).
#pragma once

#include <string>

#include "src/status.h"

namespace tinygltf {
class Model;
}

namespace bvhfit {

// The compact JSON that tinygltf writes into a .glb for `model`, with buffer 0 (if any)
// made the BIN chunk without its bytes: SaveGltfModelInPlace's JSON chunk (src/gltf_model.h)
// before buffer 0's byteLength is set (here it is 0), trailing padding removed. Images
// that are not in a buffer view go through no image writer: callers pass models whose
// images all are.
Status GlbJsonText(const tinygltf::Model& model, std::string* json);

}  // namespace bvhfit
