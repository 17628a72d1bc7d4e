#include "src/skinned_mesh.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <map>
#include <memory>
#include <utility>

#include <fmt/format.h>
#include <tiny_gltf.h>

#include "src/gltf_model.h"

namespace bvhfit {
namespace {

Eigen::Matrix4d ToMatrix(const Transform& t) {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.topLeftCorner<3, 3>() = t.rotation.toRotationMatrix();
  m.topRightCorner<3, 1>() = t.translation;
  return m;
}

size_t ComponentBytes(int type) {
  switch (type) {
    case TINYGLTF_COMPONENT_TYPE_BYTE:
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE: return 1;
    case TINYGLTF_COMPONENT_TYPE_SHORT:
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: return 2;
    case TINYGLTF_COMPONENT_TYPE_INT:
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT:
    case TINYGLTF_COMPONENT_TYPE_FLOAT: return 4;
    default: return 0;
  }
}

double ReadComponent(const unsigned char* p, int type, bool normalized) {
  switch (type) {
    case TINYGLTF_COMPONENT_TYPE_BYTE: {
      const double v = static_cast<double>(*reinterpret_cast<const std::int8_t*>(p));
      return normalized ? std::max(v / 127.0, -1.0) : v;
    }
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE: return normalized ? *p / 255.0 : *p;
    case TINYGLTF_COMPONENT_TYPE_SHORT: {
      std::int16_t v;
      std::memcpy(&v, p, 2);
      return normalized ? std::max(v / 32767.0, -1.0) : v;
    }
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: {
      std::uint16_t v;
      std::memcpy(&v, p, 2);
      return normalized ? v / 65535.0 : v;
    }
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT: {
      std::uint32_t v;
      std::memcpy(&v, p, 4);
      return v;
    }
    case TINYGLTF_COMPONENT_TYPE_INT: {
      std::int32_t v;
      std::memcpy(&v, p, 4);
      return v;
    }
    default: {
      float v;
      std::memcpy(&v, p, 4);
      return v;
    }
  }
}

// count x components values of an accessor, every byte range checked against its buffer.
Status ReadAccessor(const tinygltf::Model& model, const std::string& path, int index, int components,
                    std::vector<double>* out) {
  const std::string what = fmt::format("{}: accessors[{}]", path, index);
  if (index < 0 || index >= static_cast<int>(model.accessors.size())) {
    return Status::Error(fmt::format("{}: accessor {} does not exist", path, index));
  }
  const tinygltf::Accessor& a = model.accessors[index];
  if (a.sparse.isSparse) return Status::Error(what + ": sparse accessors are not read for skinning");
  if (tinygltf::GetNumComponentsInType(static_cast<uint32_t>(a.type)) != components) {
    return Status::Error(fmt::format("{}: expected {} components per element", what, components));
  }
  const size_t component = ComponentBytes(a.componentType);
  if (component == 0) return Status::Error(what + ": unknown componentType");
  out->assign(a.count * static_cast<size_t>(components), 0.0);
  if (a.bufferView < 0) return Status::Ok();  // all zeros, as the spec says
  if (a.bufferView >= static_cast<int>(model.bufferViews.size())) return Status::Error(what + ": no such bufferView");
  const tinygltf::BufferView& view = model.bufferViews[a.bufferView];
  if (view.buffer < 0 || view.buffer >= static_cast<int>(model.buffers.size())) {
    return Status::Error(what + ": no such buffer");
  }
  const std::vector<unsigned char>& data = model.buffers[view.buffer].data;
  const size_t element = component * static_cast<size_t>(components);
  const size_t stride = view.byteStride > 0 ? view.byteStride : element;
  const size_t start = view.byteOffset + a.byteOffset;
  if (a.count > 0) {
    const size_t last = start + (a.count - 1) * stride + element;
    if (last > data.size() || last > view.byteOffset + view.byteLength || stride < element) {
      return Status::Error(what + ": data lies outside its bufferView or buffer");
    }
  }
  for (size_t i = 0; i < a.count; ++i) {
    const unsigned char* p = data.data() + start + i * stride;
    for (int c = 0; c < components; ++c) {
      (*out)[i * components + c] = ReadComponent(p + c * component, a.componentType, a.normalized);
    }
  }
  return Status::Ok();
}

int Attribute(const tinygltf::Primitive& primitive, const char* name) {
  const auto it = primitive.attributes.find(name);
  return it == primitive.attributes.end() ? -1 : it->second;
}

// Appends one vertex set (POSITION, JOINTS_0 and WEIGHTS_0 accessors) to the mesh.
Status AppendVertices(const tinygltf::Model& model, const std::string& path, const std::vector<int>& rig_of_skin_joint,
                      int pos, int jnt, int wgt, SkinnedMesh* out, size_t* count) {
  std::vector<double> positions, joints, weights;
  if (Status s = ReadAccessor(model, path, pos, 3, &positions); !s) return s;
  if (Status s = ReadAccessor(model, path, jnt, 4, &joints); !s) return s;
  if (Status s = ReadAccessor(model, path, wgt, 4, &weights); !s) return s;
  const size_t n = positions.size() / 3;
  if (joints.size() / 4 != n || weights.size() / 4 != n) {
    return Status::Error(fmt::format("{}: accessors[{}]: a skinned primitive's POSITION, JOINTS_0 and WEIGHTS_0 "
                                     "differ in count", path, pos));
  }
  for (size_t v = 0; v < n; ++v) {
    out->bind_positions.emplace_back(static_cast<float>(positions[3 * v]), static_cast<float>(positions[3 * v + 1]),
                                     static_cast<float>(positions[3 * v + 2]));
    std::array<int, 4> j = {0, 0, 0, 0};
    std::array<float, 4> w = {0, 0, 0, 0};
    float sum = 0;
    for (int k = 0; k < 4; ++k) {
      const double skin_joint = joints[4 * v + k];
      const int r = skin_joint >= 0 && skin_joint < static_cast<double>(rig_of_skin_joint.size())
                        ? rig_of_skin_joint[static_cast<size_t>(skin_joint)]
                        : -1;
      const double weight = weights[4 * v + k];
      if (r < 0 || !(weight > 0)) continue;
      j[k] = r;
      w[k] = static_cast<float>(weight);
      sum += w[k];
    }
    if (sum > 0) {
      for (float& x : w) x /= sum;
    }
    out->joints.push_back(j);
    out->weights.push_back(w);
  }
  *count = n;
  return Status::Ok();
}

// Rigs whose loader read the mesh with the skeleton (Assimp rigs): the same posing rule,
// with the bind world matrices in place of glTF's inverse bind matrices.
Status SkinnedMeshFromRig(const Rig& rig, SkinnedMesh* out) {
  const RigMesh& mesh = *rig.mesh;
  const std::vector<Transform> rest = RestWorld(rig.skeleton);
  out->joint_from_bind.assign(rig.skeleton.size(), Eigen::Matrix4d::Identity());
  for (int r = 0; r < rig.skeleton.size() && r < static_cast<int>(mesh.bind_world_matrix.size()); ++r) {
    const Eigen::Matrix4d rest_full =
        r < static_cast<int>(rig.gltf_rest_world_matrix.size()) ? rig.gltf_rest_world_matrix[r] : ToMatrix(rest[r]);
    out->joint_from_bind[r] = ToMatrix(rest[r].Inverse()) * rest_full * mesh.bind_world_matrix[r].inverse();
  }
  for (const Vec3& p : mesh.bind_world_positions) out->bind_positions.push_back(p.cast<float>());
  out->joints = mesh.joints;
  out->weights = mesh.weights;
  out->triangles = mesh.triangles;
  out->triangle_rgb = mesh.triangle_rgb;
  if (out->triangles.empty()) return Status::Error(fmt::format("{}: --mesh found no skinned triangles", rig.path));
  SkinVertices(*out, rest, &out->rest_positions);
  return Status::Ok();
}

}  // namespace

namespace {

// joint_from_bind of every rig joint the skin lists (glTF's inverse bind matrices taken to
// the rig's rest), and the rig joint of each skin joint (-1: not in the rig).
Status ReadSkinJoints(const tinygltf::Model& model, const Rig& rig, const std::vector<Transform>& rest,
                      std::vector<int>* rig_of_skin_joint, SkinnedMesh* out) {
  const tinygltf::Skin& skin = model.skins[rig.skin];
  std::vector<int> rig_of_node(model.nodes.size(), -1);
  for (size_t j = 0; j < rig.gltf_node.size(); ++j) {
    const int node = rig.gltf_node[j];
    if (node >= 0 && node < static_cast<int>(rig_of_node.size())) rig_of_node[node] = static_cast<int>(j);
  }
  std::vector<double> ibm;
  if (skin.inverseBindMatrices >= 0) {
    if (Status s = ReadAccessor(model, rig.path, skin.inverseBindMatrices, 16, &ibm); !s) return s;
    if (ibm.size() < skin.joints.size() * 16) {
      return Status::Error(fmt::format("{}: skins[{}]: fewer inverseBindMatrices than joints", rig.path, rig.skin));
    }
  }
  out->joint_from_bind.assign(rig.skeleton.size(), Eigen::Matrix4d::Identity());
  rig_of_skin_joint->assign(skin.joints.size(), -1);
  for (size_t i = 0; i < skin.joints.size(); ++i) {
    const int node = skin.joints[i];
    const int r = node >= 0 && node < static_cast<int>(rig_of_node.size()) ? rig_of_node[node] : -1;
    if (r < 0) continue;
    (*rig_of_skin_joint)[i] = r;
    Eigen::Matrix4d inverse_bind = Eigen::Matrix4d::Identity();
    if (!ibm.empty()) inverse_bind = Eigen::Map<const Eigen::Matrix4d>(ibm.data() + 16 * i);  // column-major
    const Eigen::Matrix4d rest_full = r < static_cast<int>(rig.gltf_rest_world_matrix.size())
                                          ? rig.gltf_rest_world_matrix[r]
                                          : ToMatrix(rest[r]);
    out->joint_from_bind[r] = ToMatrix(rest[r].Inverse()) * rest_full * inverse_bind;
  }
  return Status::Ok();
}

// A primitive's material colour (baseColorFactor), light grey without one.
std::array<float, 3> PrimitiveColour(const tinygltf::Model& model, const tinygltf::Primitive& primitive) {
  std::array<float, 3> rgb = {0.8f, 0.8f, 0.8f};
  if (primitive.material >= 0 && primitive.material < static_cast<int>(model.materials.size())) {
    const std::vector<double>& f = model.materials[primitive.material].pbrMetallicRoughness.baseColorFactor;
    if (f.size() >= 3) rgb = {static_cast<float>(f[0]), static_cast<float>(f[1]), static_cast<float>(f[2])};
  }
  return rgb;
}

// The primitive's triangles (its indices, else its vertices in order) on the vertex set
// that starts at `base` and holds `count` vertices.
Status AppendTriangles(const tinygltf::Model& model, const std::string& path, const tinygltf::Primitive& primitive,
                       int base, size_t count, SkinnedMesh* out) {
  std::vector<double> indices;
  if (primitive.indices >= 0) {
    if (Status s = ReadAccessor(model, path, primitive.indices, 1, &indices); !s) return s;
  } else {
    for (size_t i = 0; i < count; ++i) indices.push_back(static_cast<double>(i));
  }
  const std::array<float, 3> rgb = PrimitiveColour(model, primitive);
  for (size_t t = 0; t + 2 < indices.size(); t += 3) {
    std::array<int, 3> tri;
    bool ok = true;
    for (int k = 0; k < 3; ++k) {
      const double index = indices[t + k];
      ok = ok && index >= 0 && index < static_cast<double>(count);
      tri[k] = base + static_cast<int>(index);
    }
    if (!ok) {
      return Status::Error(
          fmt::format("{}: accessors[{}]: a triangle index is past the primitive's vertices", path, primitive.indices));
    }
    out->triangles.push_back(tri);
    out->triangle_rgb.push_back(rgb);
  }
  return Status::Ok();
}

// Primitives often share one vertex set (one per material): each set is read once.
using VertexSets = std::map<std::array<int, 3>, std::pair<int, size_t>>;  // accessors -> first vertex, count

// One skinned triangle primitive (others are skipped): its vertex set, then its triangles.
Status AppendSkinnedPrimitive(const tinygltf::Model& model, const std::string& path,
                              const std::vector<int>& rig_of_skin_joint, const tinygltf::Primitive& primitive,
                              VertexSets* vertex_sets, SkinnedMesh* out) {
  const int mode = primitive.mode < 0 ? TINYGLTF_MODE_TRIANGLES : primitive.mode;
  const int pos = Attribute(primitive, "POSITION");
  const int jnt = Attribute(primitive, "JOINTS_0");
  const int wgt = Attribute(primitive, "WEIGHTS_0");
  if (mode != TINYGLTF_MODE_TRIANGLES || pos < 0 || jnt < 0 || wgt < 0) return Status::Ok();
  const auto known = vertex_sets->find({pos, jnt, wgt});
  int base = static_cast<int>(out->bind_positions.size());
  size_t n = 0;
  if (known != vertex_sets->end()) {
    base = known->second.first;
    n = known->second.second;
  } else if (Status s = AppendVertices(model, path, rig_of_skin_joint, pos, jnt, wgt, out, &n); !s) {
    return s;
  }
  (*vertex_sets)[{pos, jnt, wgt}] = {base, n};
  return AppendTriangles(model, path, primitive, base, n, out);
}

}  // namespace

Status LoadSkinnedMesh(const Rig& rig, SkinnedMesh* out) {
  *out = SkinnedMesh();
  if (rig.mesh) return SkinnedMeshFromRig(rig, out);
  if (rig.format != "gltf" || rig.skin < 0) {
    return Status::Error(fmt::format("{}: no skinned mesh: expected a glTF or Assimp rig with a skin", rig.path));
  }
  // The process's parse, read in place: a copy of the whole model (every buffer, every
  // animation's accessors) cost more than reading the mesh out of it.
  std::shared_ptr<const tinygltf::Model> shared;
  if (Status s = LoadGltfModelShared(rig.path, &shared); !s) return s;
  const tinygltf::Model& model = *shared;
  if (rig.skin >= static_cast<int>(model.skins.size())) return Status::Error(rig.path + ": the rig's skin is gone");
  const std::vector<Transform> rest = RestWorld(rig.skeleton);
  std::vector<int> rig_of_skin_joint;
  if (Status s = ReadSkinJoints(model, rig, rest, &rig_of_skin_joint, out); !s) return s;
  VertexSets vertex_sets;
  for (const tinygltf::Node& node : model.nodes) {
    if (node.mesh < 0 || node.skin != rig.skin || node.mesh >= static_cast<int>(model.meshes.size())) continue;
    for (const tinygltf::Primitive& primitive : model.meshes[node.mesh].primitives) {
      if (Status s = AppendSkinnedPrimitive(model, rig.path, rig_of_skin_joint, primitive, &vertex_sets, out); !s) {
        return s;
      }
    }
  }
  if (out->triangles.empty()) {
    return Status::Error(fmt::format("{}: no triangles are skinned with skins[{}]", rig.path, rig.skin));
  }
  SkinVertices(*out, rest, &out->rest_positions);
  return Status::Ok();
}

void SkinVertices(const SkinnedMesh& mesh, const std::vector<Transform>& world_from_joint,
                  std::vector<Vec3>* positions) {
  std::vector<Eigen::Matrix4d> joint(world_from_joint.size());
  for (size_t j = 0; j < world_from_joint.size() && j < mesh.joint_from_bind.size(); ++j) {
    joint[j] = ToMatrix(world_from_joint[j]) * mesh.joint_from_bind[j];
  }
  positions->resize(mesh.bind_positions.size());
  for (size_t v = 0; v < mesh.bind_positions.size(); ++v) {
    const Eigen::Vector4d p(mesh.bind_positions[v].x(), mesh.bind_positions[v].y(), mesh.bind_positions[v].z(), 1.0);
    Eigen::Vector4d sum = Eigen::Vector4d::Zero();
    double total = 0;
    for (int k = 0; k < 4; ++k) {
      const float w = mesh.weights[v][k];
      if (w <= 0) continue;
      sum += static_cast<double>(w) * (joint[mesh.joints[v][k]] * p);
      total += w;
    }
    (*positions)[v] = total > 0 ? Vec3(sum.head<3>()) : Vec3(p.head<3>());
  }
}

namespace {

// up^T * world_from_joint * joint_from_bind: the height of a bind-space point skinned by one
// joint is this row times (p, 1). One function for the reference and the search, so that
// both do the same arithmetic.
Eigen::Vector4d HeightRow(const Eigen::Vector4d& up_direction, const Transform& world_from_joint,
                          const Eigen::Matrix4d& joint_from_bind) {
  return (up_direction.transpose() * ToMatrix(world_from_joint) * joint_from_bind).transpose();
}

// A vertex's height from the rows of its joints (rows.size() joints are posed).
double VertexHeight(const SkinnedMesh& mesh, const std::vector<Eigen::Vector4d>& rows,
                    const Eigen::Vector4d& up_direction, size_t v) {
  const Eigen::Vector4d p(mesh.bind_positions[v].x(), mesh.bind_positions[v].y(), mesh.bind_positions[v].z(), 1.0);
  double h = 0, total = 0;
  for (int k = 0; k < 4; ++k) {
    const float w = mesh.weights[v][k];
    if (w <= 0 || mesh.joints[v][k] >= static_cast<int>(rows.size())) continue;
    h += static_cast<double>(w) * rows[mesh.joints[v][k]].dot(p);
    total += w;
  }
  if (!(total > 0)) h = up_direction.dot(p);
  return h;
}

// Splits vertices[first, first + count) (one heaviest joint) into groups of at most
// kLowestVertexGroupSize, halving along the box's longest side; returns the tree node that
// holds them (a leaf per group, an inner node per split with both halves' box and joints).
int AddGroups(const SkinnedMesh& mesh, std::vector<int>* vertices, int first, int count, bool unskinned,
              LowestVertexSearch* out) {
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity()), hi = -lo;
  for (int i = first; i < first + count; ++i) {
    const Eigen::Vector3d p = mesh.bind_positions[(*vertices)[i]].cast<double>();
    lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
  }
  LowestVertexSearch::Node node;
  node.box_center = 0.5 * (lo + hi);
  node.box_half = 0.5 * (hi - lo);
  node.unskinned = unskinned;
  if (count > kLowestVertexGroupSize) {
    int axis = 0;
    (hi - lo).maxCoeff(&axis);
    const auto begin = vertices->begin() + first, middle = begin + count / 2, end = begin + count;
    std::nth_element(begin, middle, end, [&](int a, int b) {
      return mesh.bind_positions[a][axis] < mesh.bind_positions[b][axis] ||
             (mesh.bind_positions[a][axis] == mesh.bind_positions[b][axis] && a < b);
    });
    node.child[0] = AddGroups(mesh, vertices, first, count / 2, unskinned, out);
    node.child[1] = AddGroups(mesh, vertices, first + count / 2, count - count / 2, unskinned, out);
    // The halves' joints and weight sums: every vertex below this node is one of theirs.
    std::vector<int> joints;
    node.weight_min = std::numeric_limits<double>::infinity(), node.weight_max = -node.weight_min;
    for (int c : node.child) {
      const LowestVertexSearch::Node& n = out->nodes[c];
      joints.insert(joints.end(), out->node_joints.begin() + n.joint_first,
                    out->node_joints.begin() + n.joint_first + n.joint_count);
      node.weight_min = std::min(node.weight_min, n.weight_min), node.weight_max = std::max(node.weight_max, n.weight_max);
    }
    std::sort(joints.begin(), joints.end());
    joints.erase(std::unique(joints.begin(), joints.end()), joints.end());
    node.joint_first = static_cast<int>(out->node_joints.size());
    node.joint_count = static_cast<int>(joints.size());
    out->node_joints.insert(out->node_joints.end(), joints.begin(), joints.end());
    out->nodes.push_back(node);
    return static_cast<int>(out->nodes.size()) - 1;
  }
  LowestVertexSearch::Group g;
  g.box_center = node.box_center;
  g.box_half = node.box_half;
  g.first = first, g.count = count, g.unskinned = unskinned;
  g.joint_first = static_cast<int>(out->group_joints.size());
  if (!unskinned) {
    g.weight_min = std::numeric_limits<double>::infinity(), g.weight_max = 0;
    std::vector<int> joints;
    for (int i = first; i < first + count; ++i) {
      const int v = (*vertices)[i];
      double total = 0;
      for (int k = 0; k < 4; ++k) {
        if (mesh.weights[v][k] <= 0 || mesh.joints[v][k] >= static_cast<int>(mesh.joint_from_bind.size())) continue;
        total += mesh.weights[v][k];
        joints.push_back(mesh.joints[v][k]);
      }
      g.weight_min = std::min(g.weight_min, total), g.weight_max = std::max(g.weight_max, total);
    }
    std::sort(joints.begin(), joints.end());
    joints.erase(std::unique(joints.begin(), joints.end()), joints.end());
    out->group_joints.insert(out->group_joints.end(), joints.begin(), joints.end());
    out->joints.insert(out->joints.end(), joints.begin(), joints.end());
  }
  g.joint_count = static_cast<int>(out->group_joints.size()) - g.joint_first;
  node.group = static_cast<int>(out->groups.size());
  node.weight_min = g.weight_min, node.weight_max = g.weight_max;
  node.joint_first = static_cast<int>(out->node_joints.size());
  node.joint_count = g.joint_count;
  out->node_joints.insert(out->node_joints.end(), out->group_joints.begin() + g.joint_first, out->group_joints.end());
  out->groups.push_back(g);
  out->nodes.push_back(node);
  return static_cast<int>(out->nodes.size()) - 1;
}

// The lowest value of row . (p, 1) over the box, a little lower still: the bound must stay
// below every vertex's height as the reference rounds it.
double LowestOverBox(const Eigen::Vector4d& row, const Vec3& center, const Vec3& half) {
  const Vec3 r = row.head<3>();
  const double spread = r.cwiseAbs().dot(half);
  const double magnitude = r.cwiseAbs().dot(center.cwiseAbs() + half) + std::abs(row.w());
  return r.dot(center) + row.w() - spread - 1e-9 * magnitude;
}

}  // namespace

double LowestSkinnedHeight(const SkinnedMesh& mesh, const std::vector<Transform>& world_from_joint, const Vec3& up,
                           int* vertex, int* main_joint, const std::vector<int>* only) {
  // Only the height is needed: per joint the row up^T * world_i * joint_from_bind_i, so a
  // vertex costs four dot products instead of four matrix products.
  const Eigen::Vector4d plain(up.x(), up.y(), up.z(), 0.0);  // a direction: no homogeneous part
  std::vector<Eigen::Vector4d> height_row(world_from_joint.size(), Eigen::Vector4d::Zero());
  for (size_t j = 0; j < world_from_joint.size() && j < mesh.joint_from_bind.size(); ++j) {
    height_row[j] = HeightRow(plain, world_from_joint[j], mesh.joint_from_bind[j]);
  }
  double lowest = std::numeric_limits<double>::infinity();
  int best = -1;
  const size_t count = only ? only->size() : mesh.bind_positions.size();
  for (size_t i = 0; i < count; ++i) {
    const size_t v = only ? static_cast<size_t>((*only)[i]) : i;
    if (v >= mesh.bind_positions.size()) continue;
    const double h = VertexHeight(mesh, height_row, plain, v);
    if (h < lowest) lowest = h, best = static_cast<int>(v);
  }
  if (vertex) *vertex = best;
  if (main_joint) *main_joint = best >= 0 ? HeaviestJoint(mesh, best) : -1;
  return lowest;
}

LowestVertexSearch PrepareLowestVertexSearch(const SkinnedMesh& mesh, const std::vector<int>* only) {
  LowestVertexSearch out;
  out.joint_rows = mesh.joint_from_bind.size();
  std::vector<int> chosen;
  if (only) {
    for (int v : *only) {
      if (v >= 0 && v < static_cast<int>(mesh.bind_positions.size())) chosen.push_back(v);
    }
    std::sort(chosen.begin(), chosen.end());
    chosen.erase(std::unique(chosen.begin(), chosen.end()), chosen.end());
  } else {
    for (size_t v = 0; v < mesh.bind_positions.size(); ++v) chosen.push_back(static_cast<int>(v));
  }
  // By heaviest joint (-1: no weight on a posed joint, placed at its bind position).
  auto key = [&](int v) {
    bool skinned = false;
    for (int k = 0; k < 4; ++k) {
      skinned |= mesh.weights[v][k] > 0 && mesh.joints[v][k] < static_cast<int>(mesh.joint_from_bind.size());
    }
    return skinned ? HeaviestJoint(mesh, v) : -1;
  };
  std::vector<int> keys(mesh.bind_positions.size(), -1);
  for (int v : chosen) keys[v] = key(v);
  std::stable_sort(chosen.begin(), chosen.end(), [&](int a, int b) { return keys[a] < keys[b]; });
  out.vertices = chosen;
  for (size_t i = 0; i < out.vertices.size();) {
    size_t j = i;
    while (j < out.vertices.size() && keys[out.vertices[j]] == keys[out.vertices[i]]) ++j;
    out.roots.push_back(
        AddGroups(mesh, &out.vertices, static_cast<int>(i), static_cast<int>(j - i), keys[out.vertices[i]] < 0, &out));
    i = j;
  }
  std::sort(out.joints.begin(), out.joints.end());
  out.joints.erase(std::unique(out.joints.begin(), out.joints.end()), out.joints.end());
  return out;
}

namespace {

// Per-thread workspace of the search: the joints' height rows and the groups' bounds, kept
// between calls so that a query per frame (the grounding asks up to 15 per foot and frame)
// allocates nothing.
struct SearchScratch {
  std::vector<Eigen::Vector4d> rows;
  std::vector<std::pair<double, int>> stack;  // (bound, node) still to look into
};

// The lowest height any vertex below `n` can have in this pose (NaN pose: -infinity, so that
// it is visited, as the reference visits every vertex).
double NodeBound(const LowestVertexSearch& search, const LowestVertexSearch::Node& n,
                 const std::vector<Eigen::Vector4d>& rows, const Eigen::Vector4d& plain) {
  double bound;
  if (n.unskinned) {
    bound = LowestOverBox(plain, n.box_center, n.box_half);
  } else {
    double m = std::numeric_limits<double>::infinity();
    for (int k = n.joint_first; k < n.joint_first + n.joint_count; ++k) {
      m = std::min(m, LowestOverBox(rows[search.node_joints[k]], n.box_center, n.box_half));
    }
    // Sum of w_k * f_k >= (sum of w_k) * min f_k, whatever the sign of the minimum.
    bound = std::min(n.weight_min * m, n.weight_max * m);
  }
  return std::isnan(bound) ? -std::numeric_limits<double>::infinity() : bound;
}

// The lowest vertex of `search` as the reference finds it (height, vertex; ties to the lower
// index), looking only into tree nodes whose bound can hold it: depth first, the child with
// the lower bound first, so that the first group skinned is usually the answer and most of
// the mesh is left out by the bound of a node high above it. With `has_cutoff`, a node whose
// bound is not below `cutoff` is left out too: the height is then exact only where it lies
// below the cutoff (else it is some height >= cutoff, or infinity). `stop_below_cutoff`:
// return at the first vertex found below the cutoff (its height, not necessarily the lowest).
struct SearchFound {
  double lowest = std::numeric_limits<double>::infinity();
  int vertex = -1;
};
SearchFound SearchLowest(const SkinnedMesh& mesh, const LowestVertexSearch& search,
                         const std::vector<Transform>& world_from_joint, const Vec3& up, bool has_cutoff,
                         double cutoff, bool stop_below_cutoff) {
  thread_local SearchScratch scratch;
  const Eigen::Vector4d plain(up.x(), up.y(), up.z(), 0.0);
  std::vector<Eigen::Vector4d>& rows = scratch.rows;
  // Only the rows of search.joints are read (every joint a searched vertex is weighted to);
  // the size is the pose's, as the reference's, since a vertex's joints are checked against it.
  rows.resize(world_from_joint.size());
  for (int j : search.joints) rows[j] = HeightRow(plain, world_from_joint[j], mesh.joint_from_bind[j]);
  SearchFound found;
  // A node whose bound lies above the lowest vertex found (or is not below the cutoff)
  // cannot hold the answer.
  auto skipped = [&](double bound) { return bound > found.lowest || (has_cutoff && !(bound < cutoff)); };
  std::vector<std::pair<double, int>>& stack = scratch.stack;
  stack.clear();
  auto push_lower_last = [&](size_t from) {  // the lowest bound of what was pushed is popped first
    std::sort(stack.begin() + static_cast<std::ptrdiff_t>(from), stack.end(),
              [](const std::pair<double, int>& a, const std::pair<double, int>& b) { return a.first > b.first; });
  };
  for (int r : search.roots) {
    const double b = NodeBound(search, search.nodes[r], rows, plain);
    if (!skipped(b)) stack.emplace_back(b, r);
  }
  push_lower_last(0);
  while (!stack.empty()) {
    const auto [bound, index] = stack.back();
    stack.pop_back();
    if (skipped(bound)) continue;  // the lowest found since it was pushed may lie below it
    const LowestVertexSearch::Node& n = search.nodes[index];
    if (n.group >= 0) {
      const LowestVertexSearch::Group& g = search.groups[n.group];
      for (int i = g.first; i < g.first + g.count; ++i) {
        const int v = search.vertices[i];
        const double h = VertexHeight(mesh, rows, plain, static_cast<size_t>(v));
        if (h < found.lowest || (h == found.lowest && v < found.vertex)) found.lowest = h, found.vertex = v;
        if (stop_below_cutoff && h < cutoff) return found;
      }
      continue;
    }
    const size_t from = stack.size();
    for (int c : n.child) {
      const double b = NodeBound(search, search.nodes[c], rows, plain);
      if (!skipped(b)) stack.emplace_back(b, c);
    }
    push_lower_last(from);
  }
  return found;
}

bool SearchFitsPose(const SkinnedMesh& mesh, const LowestVertexSearch& search,
                    const std::vector<Transform>& world_from_joint) {
  return world_from_joint.size() == search.joint_rows && search.joint_rows == mesh.joint_from_bind.size();
}

}  // namespace

double LowestSkinnedHeight(const SkinnedMesh& mesh, const LowestVertexSearch& search,
                           const std::vector<Transform>& world_from_joint, const Vec3& up, int* vertex,
                           int* main_joint) {
  if (!SearchFitsPose(mesh, search, world_from_joint)) {
    return LowestSkinnedHeight(mesh, world_from_joint, up, vertex, main_joint, &search.vertices);
  }
  const SearchFound found = SearchLowest(mesh, search, world_from_joint, up, false, 0.0, false);
  if (vertex) *vertex = found.vertex;
  if (main_joint) *main_joint = found.vertex >= 0 ? HeaviestJoint(mesh, found.vertex) : -1;
  return found.lowest;
}

bool SkinnedBelow(const SkinnedMesh& mesh, const LowestVertexSearch& search,
                  const std::vector<Transform>& world_from_joint, const Vec3& up, double height) {
  if (std::isnan(height)) return true;  // !(lowest >= NaN)
  if (!SearchFitsPose(mesh, search, world_from_joint)) {
    return !(LowestSkinnedHeight(mesh, world_from_joint, up, nullptr, nullptr, &search.vertices) >= height);
  }
  return SearchLowest(mesh, search, world_from_joint, up, true, height, true).lowest < height;
}

double LowestSkinnedHeightBelow(const SkinnedMesh& mesh, const LowestVertexSearch& search,
                                const std::vector<Transform>& world_from_joint, const Vec3& up, double cutoff) {
  if (std::isnan(cutoff) || !SearchFitsPose(mesh, search, world_from_joint)) {
    return LowestSkinnedHeight(mesh, search, world_from_joint, up);
  }
  return SearchLowest(mesh, search, world_from_joint, up, true, cutoff, false).lowest;
}

int HeaviestJoint(const SkinnedMesh& mesh, int v) {
  int joint = -1;
  float heaviest = 0;
  for (int k = 0; k < 4; ++k) {
    if (mesh.weights[v][k] > heaviest) heaviest = mesh.weights[v][k], joint = mesh.joints[v][k];
  }
  return joint;
}

}  // namespace bvhfit
