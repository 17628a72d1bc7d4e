// Humanoid labels a glTF file gives its nodes: VRM 0.x (`extensions.VRM.humanoid.
// humanBones`, an array of {"bone", "node"}) and VRM 1.0 (`extensions.VRMC_vrm.
// humanoid.humanBones`, an object bone -> {"node"}). The mapping takes them as ground
// truth (heuristics/mapping.h SkeletonHints).
#pragma once

#include <string>

#include "src/rig.h"

namespace tinygltf {
class Model;
}  // namespace tinygltf

namespace bvhfit {

// Fills rig->humanoid_label (one per skeleton joint, through rig->gltf_node) and
// rig->humanoid_label_source. Entries that name no node of the rig, or that are not
// shaped as the VRM schema says, are skipped with a warning in rig->warnings naming
// the file and the entry; labels are optional, so they never fail a load.
void ReadHumanoidLabels(const tinygltf::Model& model, const std::string& path, Rig* rig);

}  // namespace bvhfit
