#include "src/rig_gltf.h"

#include <cmath>

#include <algorithm>
#include <cstring>
#include <map>

#include <Eigen/LU>
#include <Eigen/SVD>
#include <fmt/format.h>
#include <tiny_gltf.h>

#include "src/bvh.h"  // PrintableForMessage
#include "src/gltf_check.h"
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
  // Without the singular values: Newton's iteration for the polar factor, X <- (X +
  // X^-T) / 2, from the matrix over its uniform scale, which costs a fraction of the SVD
  // (the glTF writer decomposes every animated node of every frame). A rig's matrices
  // are rotations times a scale up to the file's float32 rounding (1e-6 off orthonormal),
  // so two or three steps reach 1e-13, the SVD's answer to within rounding; anything far
  // from that (shear, a mirror) takes the SVD.
  if (!scale_deviation && m.determinant() > 0) {
    Mat3 x = m / std::cbrt(m.determinant());
    for (int step = 0; step < 6; ++step) {
      const double off = (x.transpose() * x - Mat3::Identity()).cwiseAbs().maxCoeff();
      if (off < 1e-13) return x;
      if (off > 0.1) break;
      x = 0.5 * (x + Mat3(x.inverse().transpose()));
    }
  }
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

namespace {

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
  return Status::Ok();
}

int ChooseSkin(const tinygltf::Model& model, int requested) {
  if (requested >= 0) return requested;
  int skin_index = 0;  // the largest skin; the first one on a tie
  for (int i = 1; i < static_cast<int>(model.skins.size()); ++i) {
    if (model.skins[i].joints.size() > model.skins[skin_index].joints.size()) skin_index = i;
  }
  return skin_index;
}

std::string NodeLabel(const tinygltf::Model& model, int node) {
  const std::string& name = model.nodes[node].name;
  return name.empty() ? fmt::format("node {}", node) : fmt::format("node {} ({})", node, PrintableForMessage(name));
}

// Each node's parent, refusing nodes with two parents and out-of-range children.
Status Parents(const std::string& path, const tinygltf::Model& model, std::vector<int>* parent) {
  const int num_nodes = static_cast<int>(model.nodes.size());
  parent->assign(num_nodes, kNoParent);
  for (int i = 0; i < num_nodes; ++i) {
    for (int c : model.nodes[i].children) {
      if (c < 0 || c >= num_nodes) return Status::Error(fmt::format("{}: node {} has a child {} that does not exist", path, i, c));
      if ((*parent)[c] != kNoParent) {
        return Status::Error(fmt::format("{}: node {} is a child of both node {} and node {}; expected a tree", path, c,
                                         (*parent)[c], i));
      }
      (*parent)[c] = i;
    }
  }
  return Status::Ok();
}

// The skin's joints and every ancestor of them (`keep`), each node's number of levels
// from its root (a root is level 1), refusing cycles and rigs deeper than kMaxGltfLevels.
// Each node is walked once: a walk stops at the first node whose level is known.
struct KeptNodes {
  std::vector<bool> is_joint, keep;
  std::vector<int> joint_slot;  // index into skin.joints (and the IBM array), -1 for other nodes
};
Status KeepJointsAndAncestors(const std::string& path, const tinygltf::Model& model, int skin_index,
                              const std::vector<int>& parent, KeptNodes* out) {
  const tinygltf::Skin& skin = model.skins[skin_index];
  const int num_nodes = static_cast<int>(model.nodes.size());
  out->is_joint.assign(num_nodes, false);
  out->keep.assign(num_nodes, false);
  out->joint_slot.assign(num_nodes, -1);
  std::vector<int> level(num_nodes, 0);  // 0: not known yet
  std::vector<bool> on_walk(num_nodes, false);
  std::vector<int> walk;
  for (size_t k = 0; k < skin.joints.size(); ++k) {
    const int j = skin.joints[k];
    if (j < 0 || j >= num_nodes) return Status::Error(fmt::format("{}: skin {} names node {} that does not exist", path, skin_index, j));
    if (out->is_joint[j]) return Status::Error(fmt::format("{}: skin {} lists node {} twice", path, skin_index, j));
    out->is_joint[j] = true;
    out->joint_slot[j] = static_cast<int>(k);
    walk.clear();
    int n = j;
    for (; n != kNoParent && level[n] == 0; n = parent[n]) {
      if (on_walk[n]) return Status::Error(fmt::format("{}: node {} is its own ancestor; expected a tree", path, n));
      on_walk[n] = true;
      walk.push_back(n);
    }
    int above = n == kNoParent ? 0 : level[n];
    for (auto it = walk.rbegin(); it != walk.rend(); ++it) {
      level[*it] = ++above;
      out->keep[*it] = true;
      on_walk[*it] = false;
    }
    if (level[j] > kMaxGltfLevels) {
      return Status::Error(fmt::format("{}: skin {}: joint {} is {} levels below its root; expected at most {} (the rig "
                                       "limit, as for BVH)", path, skin_index, NodeLabel(model, j), level[j],
                                       kMaxGltfLevels));
    }
  }
  return Status::Ok();
}

// Depth-first order from the scene roots (scene.nodes order), then any other root.
std::vector<int> DepthFirstOrder(const tinygltf::Model& model, const std::vector<int>& parent,
                                 const std::vector<bool>& keep) {
  const int num_nodes = static_cast<int>(model.nodes.size());
  std::vector<int> roots;
  std::vector<bool> is_listed_root(num_nodes, false);
  auto add_root = [&](int n) {
    if (n >= 0 && n < num_nodes && keep[n] && parent[n] == kNoParent && !is_listed_root[n]) {
      is_listed_root[n] = true;
      roots.push_back(n);
    }
  };
  const int scenes = static_cast<int>(model.scenes.size());
  const int scene = model.defaultScene >= 0 && model.defaultScene < scenes ? model.defaultScene : 0;
  if (scene < scenes) {
    for (int n : model.scenes[scene].nodes) add_root(n);
  }
  for (int n = 0; n < num_nodes; ++n) add_root(n);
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
  return order;
}

// A rest matrix the rig can be built from: finite, and no direction squashed to nothing.
// The 3x3 part's singular values tell; ratios below 1e-9 are a zero scale in practice.
const char* DegenerateMatrix(const Mat4& m) {
  if (!m.allFinite()) return "is not finite (its numbers overflow when multiplied down the hierarchy)";
  const Vec3 s = Eigen::JacobiSVD<Mat3>(m.block<3, 3>(0, 0)).singularValues();
  if (!(s[0] > 0) || s[2] <= 1e-9 * s[0]) return "is singular (it squashes a direction to nothing)";
  return nullptr;
}

// What is wrong with a node whose rest world matrix came out degenerate: its own
// transform when that is the cause, else the product with its ancestors.
std::string DescribeDegenerate(const tinygltf::Model& model, int node, const char* problem) {
  const tinygltf::Node& n = model.nodes[node];
  const Mat4 local = GltfNodeLocalMatrix(n);
  std::string own;
  if (n.matrix.size() == 16 && DegenerateMatrix(local)) {
    own = "its matrix is singular";
  } else if (n.scale.size() == 3 && DegenerateMatrix(local)) {
    const bool zero = n.scale[0] == 0 || n.scale[1] == 0 || n.scale[2] == 0;
    own = fmt::format("its scale [{}, {}, {}] has a {} component", n.scale[0], n.scale[1], n.scale[2],
                      zero ? "zero" : "near-zero");
  }
  if (own.empty()) return fmt::format("its rest world matrix {}", problem);
  return own + ", so its rest transform (and every node below it) collapses";
}

}  // namespace

Status LoadGltfRig(const std::string& path, const RigLoadOptions& options, Rig* out) {
  Rig rig;
  std::shared_ptr<const tinygltf::Model> shared;
  if (Status s = LoadGltfModelShared(path, &shared, &rig.warnings, &rig.files); !s) return s;
  const tinygltf::Model& model = *shared;
  const int num_nodes = static_cast<int>(model.nodes.size());
  if (model.skins.empty()) {
    return Status::Error(fmt::format("{}: expected a skinned glTF (a skin with joints); this file has {} nodes and no "
                                     "skin", path, num_nodes));
  }
  if (options.skin >= static_cast<int>(model.skins.size())) {
    return Status::Error(fmt::format("{}: --skin {} does not exist; the file has {} skin(s), 0..{}", path, options.skin,
                                     model.skins.size(), model.skins.size() - 1));
  }
  const int skin_index = ChooseSkin(model, options.skin);
  const tinygltf::Skin& skin = model.skins[skin_index];
  if (skin.joints.empty()) return Status::Error(fmt::format("{}: skin {} has no joints", path, skin_index));
  if (Status s = ValidateReferences(path, model, skin_index); !s) return s;

  std::vector<int> parent;
  if (Status s = Parents(path, model, &parent); !s) return s;
  KeptNodes kept;
  if (Status s = KeepJointsAndAncestors(path, model, skin_index, parent, &kept); !s) return s;
  const std::vector<int> order = DepthFirstOrder(model, parent, kept.keep);

  // Node-TRS world matrices (full affine) of every kept node, in order.
  std::vector<int> rig_index(num_nodes, -1);
  for (size_t i = 0; i < order.size(); ++i) rig_index[order[i]] = static_cast<int>(i);
  const int n = static_cast<int>(order.size());
  std::vector<int> rig_parent(n, kNoParent);
  std::vector<Mat4> node_world(n), rest_world(n);
  for (int i = 0; i < n; ++i) {
    const int node = order[i];
    rig_parent[i] = parent[node] == kNoParent ? kNoParent : rig_index[parent[node]];
    const Mat4 local = GltfNodeLocalMatrix(model.nodes[node]);
    node_world[i] = rig_parent[i] == kNoParent ? local : Mat4(node_world[rig_parent[i]] * local);
  }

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
  // The top-most skin joint at or above each kept node (-1: none), parents first.
  std::vector<int> top_joint(n, -1);
  for (int i = 0; i < n; ++i) {
    const int p = rig_parent[i];
    top_joint[i] = p != kNoParent && top_joint[p] >= 0 ? top_joint[p] : (kept.is_joint[order[i]] ? i : -1);
  }
  for (int i = 0; i < n; ++i) {
    const int node = order[i];
    const int p = rig_parent[i];
    if (rig.rest == RestSource::kBind && kept.is_joint[node]) {
      // The skeleton root's parent space: the node world of the parent of the top-most
      // skin joint above (or at) this one.
      const int top_parent = rig_parent[top_joint[i]];
      const Mat4 bind_space = top_parent == kNoParent ? Mat4::Identity() : node_world[top_parent];
      const Mat4& m = ibm[kept.joint_slot[node]];
      if (!m.allFinite() || std::abs(m.block<3, 3>(0, 0).determinant()) < 1e-12) {
        return Status::Error(fmt::format("{}: skin {}: the inverse bind matrix of joint node {} is singular or not finite", path,
                                         skin_index, node));
      }
      rest_world[i] = bind_space * m.inverse();
    } else {
      rest_world[i] = p < 0 ? node_world[i] : Mat4(rest_world[p] * GltfNodeLocalMatrix(model.nodes[node]));
    }
    // Parents come first, so the first degenerate node in order is where it starts.
    if (const char* problem = DegenerateMatrix(rest_world[i])) {
      return Status::Error(fmt::format("{}: {}: {}; expected an invertible rest transform (--rest {}{})", path,
                                       NodeLabel(model, node), DescribeDegenerate(model, node, problem),
                                       RestSourceName(rig.rest),
                                       rig.rest == RestSource::kNode && skin.inverseBindMatrices >= 0
                                           ? "; --rest bind takes the rest from the inverse bind matrices instead"
                                           : ""));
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
    if (name.empty()) name = fmt::format("{}_{}", kept.is_joint[node] ? "joint" : "node", node);
    const int p = rig_parent[i];
    const Transform local = p == kNoParent ? rigid_world[i] : rigid_world[p].Inverse() * rigid_world[i];
    rig.skeleton.Add(name, p, local);
    rig.gltf_node.push_back(node);
    rig.is_skin_joint.push_back(kept.is_joint[node]);
    rig.gltf_rest_world_matrix.push_back(rest_world[i]);
  }
  ReadHumanoidLabels(model, path, &rig);
  *out = std::move(rig);
  return Status::Ok();
}

}  // namespace bvhfit
