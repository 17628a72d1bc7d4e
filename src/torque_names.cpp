#include "src/torque_names.h"

#include <cctype>

#include <fmt/format.h>
#include <tiny_gltf.h>

#include "src/gltf_model.h"

namespace bvhfit {
namespace {

std::string Lower(const std::string& s) {
  std::string out = s;
  for (char& c : out) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return out;
}

}  // namespace

std::string AssimpGltfNodeName(const std::string& name, int gltf_index) {
  return name.empty() ? fmt::format("nodes[{}]", gltf_index) : name;
}

std::string TorqueUniqueSuffix(int i) {
  std::string suffix;
  for (int value = i; value != 0; value >>= 4) suffix += static_cast<char>('A' + (value & 0xF));
  return suffix;
}

TorqueShape TorqueShapeFromAssimp(const std::vector<AssimpNode>& assimp_nodes, int num_rig_nodes) {
  TorqueShape shape;
  shape.node_of_rig.assign(static_cast<size_t>(std::max(0, num_rig_nodes)), -1);
  std::vector<int> shape_index(assimp_nodes.size(), -1);
  std::vector<bool> skipped(assimp_nodes.size(), false);
  std::vector<std::string> taken;  // lower-case names already in the shape, in order
  for (size_t i = 0; i < assimp_nodes.size(); ++i) {
    const AssimpNode& a = assimp_nodes[i];
    const int parent = a.parent;
    // A bounds node is not a shape node, and recurseSubshape does not descend into it.
    if (parent != kNoParent && skipped[parent]) {
      skipped[i] = true;
      continue;
    }
    const std::string name = a.name.empty() ? "null" : a.name;
    if (Lower(name) == "bounds") {
      skipped[i] = true;
      continue;
    }
    std::string unique = name;
    // getUniqueName tries 0x10000 counters and falls back to the bare name.
    for (int k = 0; k < 0x10000; ++k) {
      const std::string candidate = name + TorqueUniqueSuffix(k);
      const std::string key = Lower(candidate);
      bool free = true;
      for (const std::string& t : taken) {
        if (t == key) {
          free = false;
          break;
        }
      }
      if (free) {
        unique = candidate;
        break;
      }
    }
    TorqueShapeNode node;
    node.name = unique;
    node.assimp_name = a.name;
    node.parent = parent == kNoParent ? kNoParent : shape_index[parent];
    node.rig_node = a.rig_node;
    shape_index[i] = static_cast<int>(shape.nodes.size());
    if (a.rig_node >= 0 && a.rig_node < num_rig_nodes) shape.node_of_rig[a.rig_node] = shape_index[i];
    taken.push_back(Lower(unique));
    shape.nodes.push_back(std::move(node));
  }
  return shape;
}

std::vector<AssimpNode> AssimpNodesOfBvh(const Skeleton& skeleton) {
  std::vector<AssimpNode> out;
  if (skeleton.size() == 0) return out;
  // assimp reads one ROOT: the first root's subtree, joints in file order (depth-first).
  auto visit = [&](auto&& self, int joint, int parent) -> void {
    const int me = static_cast<int>(out.size());
    out.push_back(AssimpNode{skeleton.names[joint], parent, joint});
    for (int child : skeleton.Children(joint)) self(self, child, me);
    if (joint < static_cast<int>(skeleton.end_sites.size())) {
      for (size_t e = 0; e < skeleton.end_sites[joint].size(); ++e) {
        out.push_back(AssimpNode{"EndSite_" + skeleton.names[joint], me, -1});
      }
    }
  };
  visit(visit, 0, kNoParent);
  return out;
}

namespace {

// assimp's tree of a glTF model: the default scene's roots (one: itself the root; else a
// made-up "ROOT"), children in order. `rig_of_gltf` maps glTF node -> rig index.
std::vector<AssimpNode> AssimpNodesOfGltf(const tinygltf::Model& model, const std::vector<int>& rig_of_gltf) {
  const int num_nodes = static_cast<int>(model.nodes.size());
  const int num_scenes = static_cast<int>(model.scenes.size());
  const int scene = model.defaultScene >= 0 && model.defaultScene < num_scenes ? model.defaultScene : 0;
  std::vector<int> roots;
  if (scene < num_scenes) {
    for (int n : model.scenes[scene].nodes) {
      if (n >= 0 && n < num_nodes) roots.push_back(n);
    }
  }
  std::vector<AssimpNode> out;
  std::vector<bool> visited(num_nodes, false);  // a malformed file must not loop
  // Iterative depth-first walk: (glTF node, parent index in `out`).
  std::vector<std::pair<int, int>> stack;
  int top_parent = kNoParent;
  if (roots.size() != 1) {
    out.push_back(AssimpNode{"ROOT", kNoParent, -1});
    top_parent = 0;
  }
  for (auto it = roots.rbegin(); it != roots.rend(); ++it) stack.emplace_back(*it, top_parent);
  while (!stack.empty()) {
    const auto [n, parent] = stack.back();
    stack.pop_back();
    if (visited[n]) continue;
    visited[n] = true;
    const int me = static_cast<int>(out.size());
    out.push_back(AssimpNode{AssimpGltfNodeName(model.nodes[n].name, n), parent, rig_of_gltf[n]});
    const std::vector<int>& children = model.nodes[n].children;
    for (auto it = children.rbegin(); it != children.rend(); ++it) {
      if (*it >= 0 && *it < num_nodes) stack.emplace_back(*it, me);
    }
  }
  return out;
}

}  // namespace

Status TorqueShapeOfRig(const Rig& rig, TorqueShape* out) {
  const int num_rig = rig.skeleton.size();
  if (rig.format == "dts") {  // a Torque shape: its nodes, names and order are the shape's own
    out->nodes.clear();
    out->node_of_rig.resize(static_cast<size_t>(num_rig));
    for (int i = 0; i < num_rig; ++i) {
      out->nodes.push_back(TorqueShapeNode{rig.skeleton.names[i], rig.skeleton.names[i], rig.skeleton.parents[i], i});
      out->node_of_rig[static_cast<size_t>(i)] = i;
    }
    return Status::Ok();
  }
  if (rig.format != "gltf") {
    *out = TorqueShapeFromAssimp(AssimpNodesOfBvh(rig.skeleton), num_rig);
    return Status::Ok();
  }
  tinygltf::Model model;
  if (Status s = LoadGltfModel(rig.path, &model); !s) return s;
  std::vector<int> rig_of_gltf(model.nodes.size(), -1);
  for (int i = 0; i < static_cast<int>(rig.gltf_node.size()) && i < num_rig; ++i) {
    const int g = rig.gltf_node[i];
    if (g < 0 || g >= static_cast<int>(model.nodes.size())) {
      return Status::Error(fmt::format("{}: rig node {} names glTF node {} that the file does not have", rig.path, i, g));
    }
    rig_of_gltf[g] = i;
  }
  *out = TorqueShapeFromAssimp(AssimpNodesOfGltf(model, rig_of_gltf), num_rig);
  return Status::Ok();
}

Status TorqueDefaultLocal(const Rig& rig, std::vector<Transform>* default_local) {
  if (rig.format != "gltf" || rig.rest == RestSource::kNode) {
    *default_local = rig.skeleton.rest_local;
    return Status::Ok();
  }
  // The same rig with its rest from the node TRS (orthonormalised the same way, so the
  // translations are in the units Torque's getLocalNodeMatrix leaves after removing scale).
  Rig node_rig;
  RigLoadOptions options;
  options.rest = RestSource::kNode;
  options.skin = rig.skin;
  if (Status s = LoadRig(rig.path, options, &node_rig); !s) return s;
  if (node_rig.skeleton.names != rig.skeleton.names || node_rig.gltf_node != rig.gltf_node) {
    return Status::Error(fmt::format("{}: the rig's nodes changed while it was read again for its node TRS", rig.path));
  }
  *default_local = node_rig.skeleton.rest_local;
  return Status::Ok();
}

}  // namespace bvhfit
