// Target (and source) rigs from any file: BVH, glTF 2.0 (.gltf/.glb). One Skeleton model.
#pragma once

#include <array>
#include <memory>
#include <string>
#include <vector>

#include "src/bvh.h"
#include "src/skeleton.h"
#include "src/status.h"

namespace bvhfit {

enum class RestSource { kBind, kNode };  // glTF: inverseBindMatrices, or the nodes' TRS

struct RigLoadOptions {
  RestSource rest = RestSource::kBind;
  int skin = -1;  // glTF / Assimp skin index; -1 picks the skin with the most joints
};

// The skinned triangles a loader read together with the skeleton (Assimp rigs; glTF
// meshes are read from the file again by render --mesh and the floor measure). Positions
// are in the rig's world units and axes, as the mesh was bound: a vertex's posed world
// position is sum_i w_i * world_i * bind_world_matrix[j_i]^-1 * bind_world_position.
struct RigMesh {
  std::vector<Vec3> bind_world_positions;
  std::vector<std::array<int, 4>> joints;     // skeleton indices
  std::vector<std::array<float, 4>> weights;  // normalised to sum 1
  std::vector<std::array<int, 3>> triangles;
  std::vector<std::array<float, 3>> triangle_rgb;  // material diffuse colour, 0..1
  // Per skeleton joint: its full world matrix when the mesh was bound (identity for
  // joints that skin nothing).
  std::vector<Eigen::Matrix4d> bind_world_matrix;
};

// A rig: the skeleton whose indices a cfg's second column uses (the order `info` prints).
//
// glTF rigs hold the chosen skin's joints plus every ancestor of them up to the scene
// root (Armature, Z_UP, ...), because those ancestors move the joints in world space.
// Order: depth-first from the scene's root nodes (in `scene.nodes` order), children in
// each node's `children` order, keeping only those nodes; so parent < index and the
// world frame of the skeleton is the glTF scene frame. Unnamed nodes are named after
// their glTF node index: `joint_<n>` for skin joints, `node_<n>` for other nodes.
//
// Rest pose of a glTF skin joint with rest == kBind: world_from_joint = M * inverse(IBM),
// where M is the node-TRS world matrix of the parent of the joint's top-most skin-joint
// ancestor (the skeleton root's parent space: Z_UP / Armature). That is the space the mesh
// was bound in whenever node pose and bind pose agree, which this loader's tests check on
// every such file. Non-joint nodes take their node TRS on top of their parent. Matrices
// with scale or shear are orthonormalised (SVD, nearest rotation) and keep their
// translation, so world positions stay exact; a warning says when the scale was not ~1.
// Without inverseBindMatrices the rest falls back to the node TRS (with a warning).
struct Rig {
  std::string path;
  std::string format;       // "bvh", "gltf" or "assimp" (src/rig_assimp.h: .fbx, .dae, .x, ...)
  Skeleton skeleton;
  // glTF only: the file's node index for each skeleton joint (else empty).
  std::vector<int> gltf_node;
  // glTF and Assimp: true for skin joints, false for their non-joint ancestors (Armature, Z_UP).
  std::vector<bool> is_skin_joint;
  int skin = -1;            // glTF skin used
  RestSource rest = RestSource::kNode;  // what the rest pose came from (BVH: kNode, the OFFSETs)
  // glTF and Assimp: the full world matrix (with any scale) of each node at rest, before
  // orthonormalisation, column vectors. Writers use it to keep scale when driving nodes.
  std::vector<Eigen::Matrix4d> gltf_rest_world_matrix;
  std::vector<std::string> warnings;  // orthonormalised matrices, missing IBMs, ...
  // Every file besides `path` that the rig is made of (a .gltf's buffer and image files):
  // a command's outputs must not replace any of them.
  std::vector<std::string> files;
  // Humanoid labels the file gives its nodes (VRM humanBones: "hips", "leftUpperLeg"),
  // one per skeleton joint, "" for none; empty when the file has none.
  std::vector<std::string> humanoid_label;
  std::string humanoid_label_source;  // "VRM 0.x" or "VRM 1.0"
  // Assimp rigs: the skinned mesh, read with the rig (null for other formats).
  std::shared_ptr<const RigMesh> mesh;
  // Assimp rigs: one line per skin the file has ("skin 1: 22 bones, 2 meshes, root Hips"),
  // so `info` can list what --skin N picks from.
  std::vector<std::string> skins;
};

// Loads by extension (.bvh, .gltf, .glb, .vrm, .dts (Torque); through Assimp .fbx, .dae, .x and the other
// skinned formats IsAssimpRigPath lists). Errors name the file and what was wrong.
Status LoadRig(const std::string& path, const RigLoadOptions& options, Rig* out);

// A BVH skeleton as a rig (rest = OFFSETs, rotations identity).
Rig RigFromBvh(const RawBvh& bvh, const std::string& path);

const char* RestSourceName(RestSource rest);  // "bind", "node"
// "bind" / "node"; false otherwise.
bool ParseRestSource(const std::string& text, RestSource* out);

}  // namespace bvhfit
