// Target (and source) rigs from any file: BVH, glTF 2.0 (.gltf/.glb). One Skeleton model.
#pragma once

#include <string>
#include <vector>

#include "src/skeleton.h"
#include "src/status.h"

namespace bvhfit {

enum class RestSource { kBind, kNode };  // glTF: inverseBindMatrices, or the nodes' TRS

struct RigLoadOptions {
  RestSource rest = RestSource::kBind;
  int skin = -1;  // glTF skin index; -1 picks the skin with the most joints
};

// A rig: the skeleton whose indices a cfg's second column uses (the order `info` prints).
struct Rig {
  std::string path;
  std::string format;       // "bvh" or "gltf"
  Skeleton skeleton;
  // glTF only: the file's node index for each skeleton joint (else empty).
  std::vector<int> gltf_node;
  // glTF only: true for skin joints, false for their non-joint ancestors (Armature, Z_UP).
  std::vector<bool> is_skin_joint;
  int skin = -1;            // glTF skin used
};

// Loads by extension (.bvh, .gltf, .glb). Errors name the file and what was wrong.
Status LoadRig(const std::string& path, const RigLoadOptions& options, Rig* out);

}  // namespace bvhfit
