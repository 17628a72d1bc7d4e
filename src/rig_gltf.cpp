#include "src/rig_gltf.h"

#include <cmath>

#include <algorithm>
#include <cstring>
#include <map>

#include <Eigen/SVD>
#include <fmt/format.h>
#include <tiny_gltf.h>

#include "src/gltf_model.h"
#include "src/rig_labels.h"

namespace bvhfit {
namespace {

using Mat4 = Eigen::Matrix4d;

// Reads `count` MAT4 floats from an accessor, bounds-checked.
Status ReadMat4Accessor(const tinygltf::Model& model, int accessor_index, const std::string& path,
                        std::vector<Mat4>* out) {
  if (accessor_index < 0 || accessor_index >= static_cast<int>(model.accessors.size())) {
    return Status::Error(fmt::format("{}: inverseBindMatrices accessor {} does not exist", path, accessor_index));
  }
  const tinygltf::Accessor& acc = model.accessors[accessor_index];
  if (acc.type != TINYGLTF_TYPE_MAT4 || acc.componentType != TINYGLTF_COMPONENT_TYPE_FLOAT) {
    return Status::Error(fmt::format("{}: accessor {} (inverseBindMatrices): expected MAT4 of FLOAT", path, accessor_index));
  }
  if (acc.sparse.isSparse || acc.bufferView < 0 || acc.bufferView >= static_cast<int>(model.bufferViews.size())) {
    return Status::Error(fmt::format("{}: accessor {} (inverseBindMatrices): expected a plain bufferView (sparse or "
                                     "missing data is not supported)", path, accessor_index));
  }
  const tinygltf::BufferView& view = model.bufferViews[acc.bufferView];
  if (view.buffer < 0 || view.buffer >= static_cast<int>(model.buffers.size())) {
    return Status::Error(fmt::format("{}: bufferView {}: buffer does not exist", path, acc.bufferView));
  }
  const std::vector<unsigned char>& data = model.buffers[view.buffer].data;
  const size_t stride = view.byteStride ? view.byteStride : 64;
  // Offsets and counts come from the file as 64-bit numbers: check each step against
  // what is left so no sum or product can wrap around (a wrapped check once passed and
  // the copy below read before the buffer).
  const bool in_bounds = view.byteOffset <= data.size() && view.byteLength <= data.size() - view.byteOffset &&
                         acc.byteOffset <= view.byteLength && view.byteLength - acc.byteOffset >= 64 &&
                         (acc.count == 0 || acc.count - 1 <= (view.byteLength - acc.byteOffset - 64) / stride);
  if (acc.count > 0 && !in_bounds) {
    return Status::Error(fmt::format("{}: accessor {} (inverseBindMatrices) runs past its buffer", path, accessor_index));
  }
  const size_t begin = view.byteOffset + acc.byteOffset;
  out->resize(acc.count);
  for (size_t i = 0; i < acc.count; ++i) {
    float v[16];
    std::memcpy(v, data.data() + begin + stride * i, sizeof v);
    Mat4& m = (*out)[i];
    for (int col = 0; col < 4; ++col) {
      for (int row = 0; row < 4; ++row) m(row, col) = v[col * 4 + row];
    }
  }
  return Status::Ok();
}

// Rigid part of an affine matrix: nearest rotation, translation kept.
Transform RigidPart(const Mat4& m, double* scale_deviation) {
  Transform t;
  t.rotation = Quat(NearestRotation(m.block<3, 3>(0, 0), scale_deviation)).normalized();
  t.translation = m.block<3, 1>(0, 3);
  return t;
}

}  // namespace

Mat3 NearestRotation(const Mat3& m, double* scale_deviation) {
  Eigen::JacobiSVD<Mat3> svd(m, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Mat3 u = svd.matrixU();
  const Mat3 v = svd.matrixV();
  if ((u * v.transpose()).determinant() < 0) u.col(2) = -u.col(2);
  if (scale_deviation) {
    const Vec3 s = svd.singularValues();
    *scale_deviation = std::max({std::abs(s[0] - 1), std::abs(s[1] - 1), std::abs(s[2] - 1)});
    if (m.determinant() < 0) *scale_deviation = std::max(*scale_deviation, 2.0);  // a mirror is never "rigid"
  }
  return u * v.transpose();
}

// References and numbers tinygltf accepts without checking, refused before any use.
Status ValidateReferences(const std::string& path, const tinygltf::Model& model, int skin_index) {
  const int num_nodes = static_cast<int>(model.nodes.size());
  for (size_t s = 0; s < model.scenes.size(); ++s) {
    for (int n : model.scenes[s].nodes) {
      if (n < 0 || n >= num_nodes) {
        return Status::Error(fmt::format("{}: scene {} names node {} that does not exist (0..{})", path, s, n,
                                         num_nodes - 1));
      }
    }
  }
  const int skeleton = model.skins[skin_index].skeleton;
  if (skeleton < -1 || skeleton >= num_nodes) {
    return Status::Error(fmt::format("{}: skin {}: skeleton node {} does not exist", path, skin_index, skeleton));
  }
  for (int i = 0; i < num_nodes; ++i) {
    const tinygltf::Node& node = model.nodes[i];
    for (const std::vector<double>* values : {&node.translation, &node.rotation, &node.scale, &node.matrix}) {
      for (double v : *values) {
        if (!std::isfinite(v)) {
          return Status::Error(fmt::format("{}: node {}: expected finite numbers in its transform, found {}", path, i, v));
        }
      }
    }
  }
  // A rig file may only read buffers from its own folder (or embedded ones).
  for (size_t b = 0; b < model.buffers.size(); ++b) {
    const std::string& uri = model.buffers[b].uri;
    if (uri.empty() || uri.rfind("data:", 0) == 0) continue;
    if (uri[0] == '/' || uri.find("..") != std::string::npos || uri.find("://") != std::string::npos) {
      return Status::Error(fmt::format("{}: buffer {} uri '{}' points outside the rig's folder; refused", path, b, uri));
    }
  }
  return Status::Ok();
}

Status LoadGltfRig(const std::string& path, const RigLoadOptions& options, Rig* out) {
  tinygltf::Model model;
  if (Status s = LoadGltfModel(path, &model); !s) return s;
  const int num_nodes = static_cast<int>(model.nodes.size());
  if (model.skins.empty()) {
    return Status::Error(fmt::format("{}: expected a skinned glTF (a skin with joints); this file has {} nodes and no "
                                     "skin", path, num_nodes));
  }
  int skin_index = options.skin;
  if (skin_index >= static_cast<int>(model.skins.size())) {
    return Status::Error(fmt::format("{}: --skin {} does not exist; the file has {} skin(s), 0..{}", path, skin_index,
                                     model.skins.size(), model.skins.size() - 1));
  }
  if (skin_index < 0) {
    skin_index = 0;  // the largest skin; the first one on a tie
    for (int i = 1; i < static_cast<int>(model.skins.size()); ++i) {
      if (model.skins[i].joints.size() > model.skins[skin_index].joints.size()) skin_index = i;
    }
  }
  const tinygltf::Skin& skin = model.skins[skin_index];
  if (skin.joints.empty()) return Status::Error(fmt::format("{}: skin {} has no joints", path, skin_index));
  if (Status s = ValidateReferences(path, model, skin_index); !s) return s;

  // Parents, refusing nodes with two parents and out-of-range children.
  std::vector<int> parent(num_nodes, kNoParent);
  for (int i = 0; i < num_nodes; ++i) {
    for (int c : model.nodes[i].children) {
      if (c < 0 || c >= num_nodes) return Status::Error(fmt::format("{}: node {} has a child {} that does not exist", path, i, c));
      if (parent[c] != kNoParent) {
        return Status::Error(fmt::format("{}: node {} is a child of both node {} and node {}; expected a tree", path, c,
                                         parent[c], i));
      }
      parent[c] = i;
    }
  }
  std::vector<bool> is_joint(num_nodes, false), keep(num_nodes, false);
  std::vector<int> joint_slot(num_nodes, -1);  // index into skin.joints (and the IBM array)
  for (size_t k = 0; k < skin.joints.size(); ++k) {
    const int j = skin.joints[k];
    if (j < 0 || j >= num_nodes) return Status::Error(fmt::format("{}: skin {} names node {} that does not exist", path, skin_index, j));
    if (is_joint[j]) return Status::Error(fmt::format("{}: skin {} lists node {} twice", path, skin_index, j));
    is_joint[j] = true;
    joint_slot[j] = static_cast<int>(k);
    int steps = 0;
    for (int n = j; n != kNoParent; n = parent[n]) {
      keep[n] = true;
      if (++steps > num_nodes) return Status::Error(fmt::format("{}: node {} is its own ancestor; expected a tree", path, j));
    }
  }

  // Depth-first order from the scene roots (scene.nodes order), then any other root.
  std::vector<int> roots;
  const int scene = model.defaultScene >= 0 && model.defaultScene < static_cast<int>(model.scenes.size()) ? model.defaultScene : 0;
  if (scene < static_cast<int>(model.scenes.size())) {
    for (int n : model.scenes[scene].nodes) {
      if (n >= 0 && n < num_nodes && keep[n] && parent[n] == kNoParent &&
          std::find(roots.begin(), roots.end(), n) == roots.end()) {
        roots.push_back(n);
      }
    }
  }
  for (int n = 0; n < num_nodes; ++n) {
    if (keep[n] && parent[n] == kNoParent && std::find(roots.begin(), roots.end(), n) == roots.end()) roots.push_back(n);
  }
  std::vector<int> order;
  std::vector<int> stack(roots.rbegin(), roots.rend());
  while (!stack.empty()) {
    const int n = stack.back();
    stack.pop_back();
    order.push_back(n);
    const std::vector<int>& children = model.nodes[n].children;
    for (auto it = children.rbegin(); it != children.rend(); ++it) {
      if (keep[*it]) stack.push_back(*it);
    }
  }

  // Node-TRS world matrices (full affine) of every kept node, in order.
  std::map<int, int> rig_index;
  for (size_t i = 0; i < order.size(); ++i) rig_index[order[i]] = static_cast<int>(i);
  const int n = static_cast<int>(order.size());
  std::vector<Mat4> node_world(n), rest_world(n);
  for (int i = 0; i < n; ++i) {
    const int node = order[i];
    const Mat4 local = GltfNodeLocalMatrix(model.nodes[node]);
    node_world[i] = parent[node] == kNoParent ? local : Mat4(node_world[rig_index[parent[node]]] * local);
  }

  Rig rig;
  rig.path = path;
  rig.format = "gltf";
  rig.skin = skin_index;
  rig.rest = options.rest;
  std::vector<Mat4> ibm;
  if (options.rest == RestSource::kBind) {
    if (skin.inverseBindMatrices < 0) {
      rig.rest = RestSource::kNode;
      rig.warnings.push_back(fmt::format("{}: skin {} has no inverseBindMatrices; rest pose taken from the node TRS",
                                         path, skin_index));
    } else {
      if (Status s = ReadMat4Accessor(model, skin.inverseBindMatrices, path, &ibm); !s) return s;
      if (ibm.size() < skin.joints.size()) {
        return Status::Error(fmt::format("{}: skin {}: {} inverseBindMatrices for {} joints; expected one per joint", path,
                                         skin_index, ibm.size(), skin.joints.size()));
      }
    }
  }
  for (int i = 0; i < n; ++i) {
    const int node = order[i];
    const int p = parent[node] == kNoParent ? -1 : rig_index[parent[node]];
    if (rig.rest == RestSource::kBind && is_joint[node]) {
      // The skeleton root's parent space: the node world of the parent of the top-most
      // skin joint above (or at) this one.
      int top = node;
      for (int a = parent[node]; a != kNoParent; a = parent[a]) {
        if (is_joint[a]) top = a;
      }
      const Mat4 bind_space = parent[top] == kNoParent ? Mat4::Identity() : node_world[rig_index[parent[top]]];
      const Mat4& m = ibm[joint_slot[node]];
      if (!m.allFinite() || std::abs(m.block<3, 3>(0, 0).determinant()) < 1e-12) {
        return Status::Error(fmt::format("{}: skin {}: the inverse bind matrix of joint node {} is singular or not finite", path,
                                         skin_index, node));
      }
      rest_world[i] = bind_space * m.inverse();
    } else {
      rest_world[i] = p < 0 ? node_world[i] : Mat4(rest_world[p] * GltfNodeLocalMatrix(model.nodes[node]));
    }
  }

  std::vector<Transform> rigid_world(n);
  for (int i = 0; i < n; ++i) {
    const int node = order[i];
    double deviation = 0.0;
    rigid_world[i] = RigidPart(rest_world[i], &deviation);
    if (deviation > 1e-3) {
      rig.warnings.push_back(fmt::format("{}: node {} ({}): rest matrix is not rigid (scale off by {:.3g}); rotation "
                                         "orthonormalised, translation kept", path, node, model.nodes[node].name, deviation));
    }
    std::string name = model.nodes[node].name;
    if (name.empty()) name = fmt::format("{}_{}", is_joint[node] ? "joint" : "node", node);
    const int p = parent[node] == kNoParent ? kNoParent : rig_index[parent[node]];
    const Transform local = p == kNoParent ? rigid_world[i] : rigid_world[p].Inverse() * rigid_world[i];
    rig.skeleton.Add(name, p, local);
    rig.gltf_node.push_back(node);
    rig.is_skin_joint.push_back(is_joint[node]);
    rig.gltf_rest_world_matrix.push_back(rest_world[i]);
  }
  ReadHumanoidLabels(model, path, &rig);
  *out = std::move(rig);
  return Status::Ok();
}

}  // namespace bvhfit
