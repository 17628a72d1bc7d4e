// What Torque does with a DSQ, for the tests, written from the engine's rules and
// independent of src/torque_names.cpp and cfg/dsq.cpp:
// - the shape Torque builds from the target (glTF through assimp: the default scene,
//   "ROOT" above several roots, "nodes[i]" for unnamed nodes; BVH: joints and
//   "EndSite_<joint>" nodes; then Torque's "null" for empty names and B, C, ... for
//   case-insensitive duplicates, depth-first), with each node's default local transform
//   (the file's node TRS made rigid the way TSShapeLoader::getLocalNodeMatrix removes
//   scale);
// - importSequences' name lookup (case-insensitive, the first node of that name);
// - the pose a keyframe gives: a node's track where the sequence has one, its default
//   elsewhere, composed down the shape's tree.
#pragma once

#include <cctype>
#include <functional>
#include <string>
#include <vector>

#include <Eigen/SVD>
#include <tiny_gltf.h>

#include "src/gltf_model.h"
#include "src/skeleton.h"
#include "tests/dsq_reader.h"

namespace bvhfit::testing {

struct EngineNode {
  std::string name;  // Torque's
  int parent = -1;
  int gltf_node = -1;  // glTF files: the file's node index, -1 for assimp's "ROOT"
  int bvh_joint = -1;  // BVH files: the joint index, -1 for End Sites
  Transform default_local;
};

inline std::string EngineLower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

// Adds `name` under Torque's rules: "null" for "", then the first free of name, nameB, ...
inline void EngineAdd(std::vector<EngineNode>* shape, EngineNode node, const std::string& file_name) {
  const std::string base = file_name.empty() ? "null" : file_name;
  auto taken = [&](const std::string& candidate) {
    for (const EngineNode& n : *shape) {
      if (EngineLower(n.name) == EngineLower(candidate)) return true;
    }
    return false;
  };
  std::string name = base;
  for (int i = 1; taken(name); ++i) {
    std::string suffix;
    for (int v = i; v; v >>= 4) suffix += static_cast<char>('A' + (v & 15));
    name = base + suffix;
  }
  node.name = name;
  shape->push_back(node);
}

inline Transform RigidOf(const Eigen::Matrix4d& m) {
  Eigen::JacobiSVD<Mat3> svd(m.block<3, 3>(0, 0), Eigen::ComputeFullU | Eigen::ComputeFullV);
  Mat3 r = svd.matrixU() * svd.matrixV().transpose();
  Transform t;
  t.rotation = Quat(r).normalized();
  t.translation = m.block<3, 1>(0, 3);
  return t;
}

inline std::vector<EngineNode> EngineShapeOfGltf(const tinygltf::Model& model) {
  std::vector<EngineNode> shape;
  const int scene = model.defaultScene >= 0 ? model.defaultScene : 0;
  const std::vector<int>& roots = model.scenes.at(scene).nodes;
  std::vector<Transform> rigid_world;  // per shape node
  int top = -1;
  if (roots.size() != 1) {
    EngineAdd(&shape, EngineNode{"", -1, -1, -1, Transform{}}, "ROOT");
    rigid_world.push_back(Transform{});
    top = 0;
  }
  std::vector<Eigen::Matrix4d> world;  // per shape node, with scale
  if (top == 0) world.push_back(Eigen::Matrix4d::Identity());
  std::function<void(int, int)> visit = [&](int g, int parent) {
    const tinygltf::Node& n = model.nodes[g];
    const Eigen::Matrix4d w =
        parent < 0 ? GltfNodeLocalMatrix(n) : Eigen::Matrix4d(world[parent] * GltfNodeLocalMatrix(n));
    const Transform rw = RigidOf(w);
    EngineNode node{"", parent, g, -1, parent < 0 ? rw : rigid_world[parent].Inverse() * rw};
    EngineAdd(&shape, node, n.name.empty() ? "nodes[" + std::to_string(g) + "]" : n.name);
    world.push_back(w);
    rigid_world.push_back(rw);
    const int me = static_cast<int>(shape.size()) - 1;
    for (int c : n.children) visit(c, me);
  };
  for (int r : roots) visit(r, top);
  return shape;
}

// A BVH target as assimp reads it: the skeleton's joints (OFFSETs, no rotation) and End Sites.
inline std::vector<EngineNode> EngineShapeOfBvh(const Skeleton& s) {
  std::vector<EngineNode> shape;
  std::function<void(int, int)> visit = [&](int j, int parent) {
    EngineAdd(&shape, EngineNode{"", parent, -1, j, s.rest_local[j]}, s.names[j]);
    const int me = static_cast<int>(shape.size()) - 1;
    for (int c = 0; c < s.size(); ++c) {
      if (s.parents[c] == j) visit(c, me);
    }
    if (j < static_cast<int>(s.end_sites.size())) {
      for (const Vec3& e : s.end_sites[j]) {
        EngineAdd(&shape, EngineNode{"", me, -1, -1, Transform{Quat::Identity(), e}}, "EndSite_" + s.names[j]);
      }
    }
  };
  visit(0, -1);
  return shape;
}

// TSShape::findName + findNode: the first node whose name matches, any case; -1 when none.
inline int EngineFindNode(const std::vector<EngineNode>& shape, const std::string& name) {
  for (size_t i = 0; i < shape.size(); ++i) {
    if (EngineLower(shape[i].name) == EngineLower(name)) return static_cast<int>(i);
  }
  return -1;
}

// World transform of every shape node at keyframe k of `d` (its only sequence, not a
// blend), as Torque3D's importSequences maps it: DSQ node i -> the shape node of its
// name; a node's rotation/translation from its track where the sequence has one, else
// its default. `unmapped` gets the DSQ names the shape does not have.
inline std::vector<Transform> EngineWorldAtKeyframe(const std::vector<EngineNode>& shape, const DsqFile& d, int k,
                                                    std::vector<std::string>* unmapped = nullptr) {
  std::vector<Transform> local(shape.size());
  for (size_t i = 0; i < shape.size(); ++i) local[i] = shape[i].default_local;
  int rot_slot = 0, trans_slot = 0;
  for (size_t i = 0; i < d.node_names.size(); ++i) {
    const int node = EngineFindNode(shape, d.node_names[i]);
    if (node < 0 && unmapped) unmapped->push_back(d.node_names[i]);
    if (d.rotation_matters.Test(static_cast<int>(i))) {
      if (node >= 0) local[node].rotation = Quat(TorqueQuatToMatrix(d.rotations[rot_slot * d.num_keyframes + k]));
      ++rot_slot;
    }
    if (d.translation_matters.Test(static_cast<int>(i))) {
      if (node >= 0) {
        const auto& t = d.translations[trans_slot * d.num_keyframes + k];
        local[node].translation = Vec3(t[0], t[1], t[2]);
      }
      ++trans_slot;
    }
  }
  std::vector<Transform> world(shape.size());
  for (size_t i = 0; i < shape.size(); ++i) {
    world[i] = shape[i].parent < 0 ? local[i] : world[shape[i].parent] * local[i];
  }
  return world;
}

}  // namespace bvhfit::testing
