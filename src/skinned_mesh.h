// The rig's skinned mesh: read from the glTF file once, posed per frame by linear blend
// skinning on the CPU (glTF 2.0 skinning: a vertex's world position is
// sum_i w_i * world_from_joint_i * inverse_bind_i * v, the mesh node's own transform
// ignored). Used by the bone measure's lowest-vertex figure (cfg/bone_measure.h) and by
// `render --mesh` (tools/render), which draws the triangles flat-shaded.
//
// Posing needs each joint's full world matrix; callers have the rig's rigid world
// transforms (rotation + translation, src/rig.h), so the constant part of each joint's rest
// world matrix that is not rigid (its scale) is kept: world_i = posed_i * rest_i^-1 * M_rest_i.
#pragma once

#include <array>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "src/conventions.h"
#include "src/rig.h"
#include "src/status.h"

namespace bvhfit {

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
// file and the accessor; a rig with no skin or no skinned triangles is an error.
Status LoadSkinnedMesh(const Rig& rig, SkinnedMesh* out);

// Vertex positions (rig world units and axes) for one pose of the rig's skeleton.
void SkinVertices(const SkinnedMesh& mesh, const std::vector<Transform>& world_from_joint,
                  std::vector<Vec3>* positions);

// The lowest skinned vertex along `up` for one pose: its height and (optional) its index
// and the rig joint with the largest weight on it. Infinity (index -1) without vertices.
// `only` (optional): consider just these vertex indices. This skins every vertex: the
// straightforward reference of the search below.
double LowestSkinnedHeight(const SkinnedMesh& mesh, const std::vector<Transform>& world_from_joint, const Vec3& up,
                           int* vertex = nullptr, int* main_joint = nullptr, const std::vector<int>* only = nullptr);

// The same lowest vertex found without skinning most of the mesh (issue 16: the per-frame
// floor measure and the foot grounding skinned every vertex of every frame). The vertices
// are grouped once, in bind space: by their heaviest joint, then split in half along the
// longest side of their box until a group holds at most kLowestVertexGroupSize. A vertex's
// height is a weighted sum of affine functions of its bind position, one per joint it is
// skinned to, so per pose a group's lowest possible height is at least (sum of its weights)
// x (the lowest of those functions over the group's box). The same holds for every split
// (the tree below): the search goes down it depth first, the half with the lower bound first,
// and leaves out every node whose bound is above the lowest vertex found, so a limb high
// above the floor costs one bound, not one per group: the result (height, vertex and main
// joint) is the reference's, bit for bit (the same arithmetic per vertex; ties go to the
// lower vertex index, as the reference's ascending scan gives them).
struct LowestVertexSearch {
  struct Group {
    Vec3 box_center = Vec3::Zero(), box_half = Vec3::Zero();  // bind space, mesh units
    int first = 0, count = 0;                                 // range of `vertices`
    int joint_first = 0, joint_count = 0;                     // range of `group_joints`
    double weight_min = 1.0, weight_max = 1.0;                // sum of a vertex's weights
    bool unskinned = false;  // vertices without weights: their bind position is their place
  };
  std::vector<Group> groups;
  std::vector<int> vertices;      // grouped
  std::vector<int> group_joints;  // per group, the rig joints its vertices are skinned to
  std::vector<int> joints;        // every joint some vertex is skinned to (rows to compute)
  size_t joint_rows = 0;          // mesh.joint_from_bind.size() it was made for
  // The splits as a tree, one per heaviest joint (`roots`): an inner node bounds both halves
  // with its box (it holds theirs), its joints (theirs together) and weight sums, so one
  // bound leaves out a whole limb's groups when it lies above the lowest vertex found.
  struct Node {
    Vec3 box_center = Vec3::Zero(), box_half = Vec3::Zero();  // bind space, mesh units
    int joint_first = 0, joint_count = 0;                     // range of `node_joints`
    double weight_min = 1.0, weight_max = 1.0;
    bool unskinned = false;
    int group = -1;           // a leaf: its group
    int child[2] = {-1, -1};  // an inner node: its halves
  };
  std::vector<Node> nodes;
  std::vector<int> node_joints;
  std::vector<int> roots;
};
constexpr int kLowestVertexGroupSize = 24;

// `only` (optional): just these vertex indices (others and out-of-range ones are left out).
LowestVertexSearch PrepareLowestVertexSearch(const SkinnedMesh& mesh, const std::vector<int>* only = nullptr);

// LowestSkinnedHeight(mesh, world_from_joint, up, vertex, main_joint, only) for the `only`
// the search was prepared with. A pose with another joint count than the mesh falls back to
// the reference.
double LowestSkinnedHeight(const SkinnedMesh& mesh, const LowestVertexSearch& search,
                           const std::vector<Transform>& world_from_joint, const Vec3& up, int* vertex = nullptr,
                           int* main_joint = nullptr);

// Threshold queries for the per-frame grounding (cfg/foot_ground.h), which needs to know only
// whether the vertices reach below a height, and the height only when they do.
// SkinnedBelow: !(LowestSkinnedHeight(mesh, search, ...) >= height), stopping at the first
// vertex found below and never skinning a group whose bound is not below `height`.
bool SkinnedBelow(const SkinnedMesh& mesh, const LowestVertexSearch& search,
                  const std::vector<Transform>& world_from_joint, const Vec3& up, double height);
// LowestSkinnedHeight(mesh, search, ...) where that lies below `cutoff` (the same bits);
// otherwise some height >= cutoff (or infinity): groups whose bound is not below the cutoff
// are skipped.
double LowestSkinnedHeightBelow(const SkinnedMesh& mesh, const LowestVertexSearch& search,
                                const std::vector<Transform>& world_from_joint, const Vec3& up, double cutoff);

// The rig joint with the largest weight on vertex `v` (-1 when it has none).
int HeaviestJoint(const SkinnedMesh& mesh, int v);

}  // namespace bvhfit
