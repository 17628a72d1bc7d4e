// glTF pieces the generators of tools/gen share.
#pragma once

#include <string>

#include <tiny_gltf.h>

#include "src/conventions.h"

namespace bvhfit::gen {

// A node named `name` whose local TRS puts it at `world_rotation` / `world_position` under
// a parent at `parent_rotation` / `parent_position` (a root: identity and the origin).
// The generators lay skeletons out in world space; glTF stores parent_from_node.
inline tinygltf::Node NodeFromWorld(const std::string& name, const Quat& parent_rotation, const Vec3& parent_position,
                                    const Quat& world_rotation, const Vec3& world_position) {
  tinygltf::Node node;
  node.name = name;
  const Quat local_rotation = (parent_rotation.conjugate() * world_rotation).normalized();
  const Vec3 local_translation = parent_rotation.conjugate() * (world_position - parent_position);
  node.rotation = {local_rotation.x(), local_rotation.y(), local_rotation.z(), local_rotation.w()};  // glTF: x,y,z,w
  node.translation = {local_translation.x(), local_translation.y(), local_translation.z()};
  return node;
}

}  // namespace bvhfit::gen
