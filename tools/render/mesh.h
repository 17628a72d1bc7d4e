// The target's skinned mesh for `render --mesh`: read from the glTF file once, posed per
// frame by linear blend skinning on the CPU (glTF 2.0 skinning: a vertex's world position
// is sum_i w_i * world_from_joint_i * inverse_bind_i * v, the mesh node's own transform
// ignored), drawn flat-shaded by tools/render.
//
// Posing needs each joint's full world matrix; the renderer has the rig's rigid world
// transforms (rotation + translation, src/rig.h), so the constant part of each joint's rest
// world matrix that is not rigid (its scale) is kept: world_i = posed_i * rest_i^-1 * M_rest_i.
#pragma once

#include <array>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "src/conventions.h"
#include "src/rig.h"
#include "src/status.h"

namespace bvhfit::render {

struct Rgb;

struct SkinnedMesh {
  std::vector<Eigen::Vector3f> bind_positions;   // the skinned primitives' POSITION, merged
  std::vector<std::array<int, 4>> joints;        // rig skeleton indices (not glTF nodes)
  std::vector<std::array<float, 4>> weights;     // normalised to sum 1
  std::vector<std::array<int, 3>> triangles;     // counter-clockwise seen from outside
  std::vector<std::array<float, 3>> triangle_rgb;  // material baseColorFactor, 0..1
  // Per rig joint: rest_world^-1 * M_rest_world * inverse_bind (identity where unused).
  std::vector<Eigen::Matrix4d> joint_from_bind;
  // The rig's rest pose skinned: the lowest vertex along each axis is the rest floor.
  std::vector<Vec3> rest_positions;
};

// Loads every triangle primitive skinned with the rig's skin (rig.skin). Errors name the
// file and the accessor; a rig with no skinned triangles is an error ("--mesh needs ...").
Status LoadSkinnedMesh(const Rig& rig, SkinnedMesh* out);

// Vertex positions (rig world units and axes) for one pose of the rig's skeleton.
void SkinVertices(const SkinnedMesh& mesh, const std::vector<Transform>& world_from_joint,
                  std::vector<Vec3>* positions);

}  // namespace bvhfit::render
