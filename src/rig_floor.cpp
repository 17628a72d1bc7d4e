// RestFloorHeight (src/rig_measure.h): the only part of the rig measures that reads meshes.
#include <algorithm>
#include <cstring>
#include <limits>

#include <fmt/format.h>
#include <tiny_gltf.h>

#include "src/gltf_model.h"
#include "src/rig_measure.h"

namespace bvhfit {
namespace {

using Mat4 = Eigen::Matrix4d;

// Lowest height along `up` of accessor `index`'s points placed by `place`; false when the
// accessor cannot be read at all.
bool LowestOfPositions(const tinygltf::Model& model, int index, const Mat4& place, const Vec3& up, double* lowest) {
  if (index < 0 || index >= static_cast<int>(model.accessors.size())) return false;
  const tinygltf::Accessor& acc = model.accessors[index];
  if (acc.type != TINYGLTF_TYPE_VEC3) return false;
  auto consider = [&](const Vec3& p) {
    const Vec3 w = (place * p.homogeneous()).head<3>();
    *lowest = std::min(*lowest, w.dot(up));
  };
  const bool plain = !acc.sparse.isSparse && !acc.normalized && acc.componentType == TINYGLTF_COMPONENT_TYPE_FLOAT &&
                     acc.bufferView >= 0 && acc.bufferView < static_cast<int>(model.bufferViews.size());
  if (plain) {
    const tinygltf::BufferView& view = model.bufferViews[acc.bufferView];
    if (view.buffer >= 0 && view.buffer < static_cast<int>(model.buffers.size())) {
      const std::vector<unsigned char>& data = model.buffers[view.buffer].data;
      const size_t stride = view.byteStride ? view.byteStride : 12;
      const bool in_bounds = stride >= 12 && view.byteOffset <= data.size() &&
                             view.byteLength <= data.size() - view.byteOffset && acc.byteOffset <= view.byteLength &&
                             view.byteLength - acc.byteOffset >= 12 &&
                             (acc.count == 0 || acc.count - 1 <= (view.byteLength - acc.byteOffset - 12) / stride);
      if (in_bounds) {
        const unsigned char* begin = data.data() + view.byteOffset + acc.byteOffset;
        for (size_t i = 0; i < acc.count; ++i) {
          float v[3];
          std::memcpy(v, begin + stride * i, sizeof v);
          consider(Vec3(v[0], v[1], v[2]));
        }
        return acc.count > 0;
      }
    }
  }
  // glTF requires min/max on POSITION: its box corners bound the points.
  if (acc.minValues.size() != 3 || acc.maxValues.size() != 3) return false;
  for (int corner = 0; corner < 8; ++corner) {
    consider(Vec3(corner & 1 ? acc.maxValues[0] : acc.minValues[0], corner & 2 ? acc.maxValues[1] : acc.minValues[1],
                  corner & 4 ? acc.maxValues[2] : acc.minValues[2]));
  }
  return true;
}

double LowestSkinnedVertex(const Rig& rig, const Vec3& up, bool* found) {
  *found = false;
  double lowest = std::numeric_limits<double>::infinity();
  if (rig.mesh) {  // read with the rig (Assimp rigs), already in the bind world
    for (const Vec3& p : rig.mesh->bind_world_positions) lowest = std::min(lowest, p.dot(up));
    *found = !rig.mesh->bind_world_positions.empty();
    return lowest;
  }
  if (rig.format != "gltf" || rig.skin < 0) return lowest;
  std::shared_ptr<const tinygltf::Model> shared;
  if (!LoadGltfModelShared(rig.path, &shared).ok()) return lowest;
  const tinygltf::Model& model = *shared;
  // Bind space: the rest world of the top-most skin joint's parent (identity at the scene root).
  Mat4 bind_space = Mat4::Identity();
  const Skeleton& s = rig.skeleton;
  for (int j = 0; j < s.size(); ++j) {
    if (j < static_cast<int>(rig.is_skin_joint.size()) && rig.is_skin_joint[j]) {
      const int p = s.parents[j];
      if (p != kNoParent && p < static_cast<int>(rig.gltf_rest_world_matrix.size())) {
        bind_space = rig.gltf_rest_world_matrix[p];
      }
      break;
    }
  }
  for (const tinygltf::Node& node : model.nodes) {
    if (node.skin != rig.skin || node.mesh < 0 || node.mesh >= static_cast<int>(model.meshes.size())) continue;
    for (const tinygltf::Primitive& primitive : model.meshes[node.mesh].primitives) {
      const auto it = primitive.attributes.find("POSITION");
      if (it == primitive.attributes.end()) continue;
      if (LowestOfPositions(model, it->second, bind_space, up, &lowest)) *found = true;
    }
  }
  return lowest;
}

}  // namespace

double LowestJointHeight(const Skeleton& s, const std::vector<Transform>& world, const Vec3& up) {
  double lowest = std::numeric_limits<double>::infinity();
  for (int j = 0; j < s.size() && j < static_cast<int>(world.size()); ++j) {
    lowest = std::min(lowest, world[j].translation.dot(up));
    if (j < static_cast<int>(s.end_sites.size())) {
      for (const Vec3& e : s.end_sites[j]) lowest = std::min(lowest, world[j].Apply(e).dot(up));
    }
  }
  return lowest;
}

double RestFloorHeight(const Rig& rig, const Vec3& up, std::string* what) {
  bool found = false;
  const double vertex = LowestSkinnedVertex(rig, up, &found);
  if (found) {
    if (what) *what = fmt::format("lowest vertex of the mesh skinned by skin {} (bind pose)", rig.skin);
    return vertex;
  }
  if (what) *what = "lowest joint or End Site (no skinned mesh)";
  return LowestJointHeight(rig.skeleton, RestWorld(rig.skeleton), up);
}

}  // namespace bvhfit
