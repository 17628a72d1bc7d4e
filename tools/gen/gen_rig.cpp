// bvhfit-gen rig -o datasets/demo_rig.gltf: the small humanoid the demo retargets onto.
//
// 24 joints with Unreal-Mannequin-style names (pelvis, spine_01, thigh_l, calf_l,
// upperarm_l ...), so the mapping has to translate names; an A-pose rest (upper arms
// 45 degrees down), the character facing +Z, Y up, metres; and NON-ALIGNED local axes:
// every joint's rest world rotation is a deterministic pseudo-random rotation, with the
// same joint positions, so a cfg that ignored rest rotations would be visibly wrong. A
// box per bone (each vertex weighted fully to its joint, wound outward, coloured by side)
// makes it a valid skinned glTF that `render --mesh` can draw.
#include <tiny_gltf.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "src/conventions.h"
#include "src/io.h"
#include "tools/gen/gen.h"
#include "tools/gen/gen_gltf.h"

namespace bvhfit::gen {
namespace {

struct JointSpec {
  std::string name;
  int parent;
  Vec3 world_position;  // metres, rest (bind) pose
};

std::vector<JointSpec> DemoJoints() {
  const double c45 = std::cos(DegToRad(45.0)), s45 = std::sin(DegToRad(45.0));
  const double upper = 0.28, lower = 0.25, hand = 0.08;
  std::vector<JointSpec> j = {
      {"root", -1, {0, 0, 0}},          {"pelvis", 0, {0, 0.98, 0}},      {"spine_01", 1, {0, 1.08, -0.01}},
      {"spine_02", 2, {0, 1.22, -0.02}}, {"spine_03", 3, {0, 1.36, -0.02}}, {"neck_01", 4, {0, 1.52, -0.01}},
      {"head", 5, {0, 1.62, 0.01}},
  };
  for (int side = 0; side < 2; ++side) {
    const double x = side == 0 ? 1.0 : -1.0;  // the character's left is +X when facing +Z
    const char* s = side == 0 ? "_l" : "_r";
    const int spine3 = 4;
    const int base = static_cast<int>(j.size());
    auto name = [&](const char* stem) { return std::string(stem) + s; };
    const Vec3 clavicle(0.04 * x, 1.46, 0.0), shoulder(0.17 * x, 1.47, -0.01);
    const Vec3 elbow = shoulder + upper * Vec3(c45 * x, -s45, 0);
    const Vec3 wrist = elbow + lower * Vec3(c45 * x, -s45, 0.02);
    j.push_back({name("clavicle"), spine3, clavicle});
    j.push_back({name("upperarm"), base, shoulder});
    j.push_back({name("lowerarm"), base + 1, elbow});
    j.push_back({name("hand"), base + 2, wrist});
    j.push_back({name("middle_01"), base + 3, wrist + hand * Vec3(c45 * x, -s45, 0)});
  }
  for (int side = 0; side < 2; ++side) {
    const double x = side == 0 ? 1.0 : -1.0;
    auto name = [&](const char* stem) { return std::string(stem) + (side == 0 ? "_l" : "_r"); };
    const int base = static_cast<int>(j.size());
    j.push_back({name("thigh"), 1, {0.09 * x, 0.93, 0}});
    j.push_back({name("calf"), base, {0.1 * x, 0.51, 0.01}});
    j.push_back({name("foot"), base + 1, {0.1 * x, 0.08, -0.02}});
    j.push_back({name("ball"), base + 2, {0.1 * x, 0.02, 0.11}});
  }
  return j;
}

// Deterministic, far from identity, the same on every platform (no std distributions,
// whose output the standard leaves to the implementation).
Quat PseudoRandomRotation(std::mt19937& rng) {
  auto uniform = [&rng]() { return (rng() + 0.5) / 4294967296.0; };
  const double u1 = uniform(), u2 = uniform(), u3 = uniform();  // Shoemake's uniform quaternion
  const double a = std::sqrt(1 - u1), b = std::sqrt(u1);
  return Quat(b * std::cos(2 * kPi * u3), a * std::sin(2 * kPi * u2), a * std::cos(2 * kPi * u2),
              b * std::sin(2 * kPi * u3))
      .normalized();
}

template <typename T>
int AddAccessor(tinygltf::Model& model, const std::vector<T>& data, int component_type, int type, size_t count,
                int target, const std::vector<double>& min = {}, const std::vector<double>& max = {}) {
  tinygltf::Buffer& buffer = model.buffers[0];
  while (buffer.data.size() % 4 != 0) buffer.data.push_back(0);
  const size_t offset = buffer.data.size();
  const size_t bytes = data.size() * sizeof(T);
  buffer.data.resize(offset + bytes);
  std::memcpy(buffer.data.data() + offset, data.data(), bytes);
  tinygltf::BufferView view;
  view.buffer = 0;
  view.byteOffset = offset;
  view.byteLength = bytes;
  if (target) view.target = target;
  model.bufferViews.push_back(view);
  tinygltf::Accessor accessor;
  accessor.bufferView = static_cast<int>(model.bufferViews.size()) - 1;
  accessor.componentType = component_type;
  accessor.type = type;
  accessor.count = count;
  accessor.minValues = min;
  accessor.maxValues = max;
  model.accessors.push_back(accessor);
  return static_cast<int>(model.accessors.size()) - 1;
}

}  // namespace

int GenRig(const Args& args) {
  std::string out;
  for (size_t i = 0; i < args.size(); ++i) {
    if ((args[i] == "-o" || args[i] == "--output") && i + 1 < args.size()) {
      out = args[++i];
    } else {
      std::fprintf(stderr, "bvhfit-gen rig: unknown argument '%s' (usage: bvhfit-gen rig -o OUT.gltf)\n",
                   args[i].c_str());
      return 2;
    }
  }
  if (out.empty()) {
    std::fprintf(stderr, "usage: bvhfit-gen rig -o OUT.gltf\n");
    return 2;
  }

  const std::vector<JointSpec> joints = DemoJoints();
  const int n = static_cast<int>(joints.size());
  std::mt19937 rng(20081214);
  std::vector<Quat> world_rotation(n);
  for (int i = 0; i < n; ++i) world_rotation[i] = i == 0 ? Quat::Identity() : PseudoRandomRotation(rng);

  tinygltf::Model model;
  model.asset.version = "2.0";
  model.asset.generator = "bvhfit-gen rig";
  model.buffers.emplace_back();
  tinygltf::Scene scene;
  scene.name = "demo_rig";
  for (int i = 0; i < n; ++i) {
    const int p = joints[i].parent;
    model.nodes.push_back(NodeFromWorld(joints[i].name, p < 0 ? Quat::Identity() : world_rotation[p],
                                        p < 0 ? Vec3::Zero() : joints[p].world_position, world_rotation[i],
                                        joints[i].world_position));
  }
  for (int i = 1; i < n; ++i) model.nodes[joints[i].parent].children.push_back(i);

  // One box per joint, along the segment to its first child (or a small cube at a leaf),
  // in the bind pose, fully weighted to that joint; thicker for the torso and the legs, so
  // `render --mesh` shows a body. Three primitives: left, right and centre parts in the
  // stick colours of tools/render.
  std::vector<float> positions;
  std::vector<std::uint16_t> joint_ids;
  std::vector<float> weights;
  std::vector<std::uint16_t> indices[3];  // centre, left, right
  Vec3 lo = Vec3::Constant(1e9), hi = Vec3::Constant(-1e9);
  auto half_width = [](const std::string& name) {
    if (name == "pelvis" || name.rfind("spine", 0) == 0) return 0.09;
    if (name == "head") return 0.08;
    if (name.rfind("thigh", 0) == 0) return 0.06;
    if (name.rfind("calf", 0) == 0 || name.rfind("foot", 0) == 0) return 0.045;
    if (name.rfind("neck", 0) == 0 || name.rfind("upperarm", 0) == 0) return 0.04;
    return 0.03;
  };
  for (int i = 1; i < n; ++i) {
    int child = -1;
    for (int c = i + 1; c < n; ++c) {
      if (joints[c].parent == i) {
        child = c;
        break;
      }
    }
    const Vec3 a = joints[i].world_position;
    const Vec3 b = child >= 0 ? joints[child].world_position
                              : a + (joints[i].name == "head" ? Vec3(0, 0.2, 0.02) : Vec3(0, 0.05, 0.03));
    const Vec3 axis = (b - a).normalized();
    const Vec3 helper = std::abs(axis.y()) < 0.9 ? Vec3::UnitY() : Vec3::UnitX();
    const double w = half_width(joints[i].name);
    const Vec3 u = axis.cross(helper).normalized() * w, v = axis.cross(u).normalized() * w;
    const std::uint16_t first = static_cast<std::uint16_t>(positions.size() / 3);
    Vec3 corners[8];
    for (int corner = 0; corner < 8; ++corner) {
      const Vec3 p = ((corner & 1) ? b : a) + ((corner & 2) ? u : -u) + ((corner & 4) ? v : -v);
      corners[corner] = p;
      for (int k = 0; k < 3; ++k) positions.push_back(static_cast<float>(p[k]));
      lo = lo.cwiseMin(p.cast<float>().cast<double>());
      hi = hi.cwiseMax(p.cast<float>().cast<double>());
      joint_ids.insert(joint_ids.end(), {static_cast<std::uint16_t>(i), 0, 0, 0});
      weights.insert(weights.end(), {1.0f, 0.0f, 0.0f, 0.0f});
    }
    const std::string& name = joints[i].name;
    const int group = name.size() > 2 && name.compare(name.size() - 2, 2, "_l") == 0   ? 1
                      : name.size() > 2 && name.compare(name.size() - 2, 2, "_r") == 0 ? 2
                                                                                         : 0;
    // 12 triangles, wound counter-clockwise seen from outside (glTF's front faces).
    const Vec3 centre = 0.5 * (a + b);
    const int faces[12][3] = {{0, 1, 3}, {0, 3, 2}, {4, 6, 7}, {4, 7, 5}, {0, 4, 5}, {0, 5, 1},
                              {2, 3, 7}, {2, 7, 6}, {0, 2, 6}, {0, 6, 4}, {1, 5, 7}, {1, 7, 3}};
    for (const auto& f : faces) {
      const Vec3 normal = (corners[f[1]] - corners[f[0]]).cross(corners[f[2]] - corners[f[0]]);
      const bool outward = normal.dot(corners[f[0]] - centre) > 0;
      const int order[3] = {f[0], outward ? f[1] : f[2], outward ? f[2] : f[1]};
      for (int k : order) indices[group].push_back(static_cast<std::uint16_t>(first + k));
    }
  }
  const size_t num_vertices = positions.size() / 3;
  const int pos_acc = AddAccessor(model, positions, TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC3, num_vertices,
                                  TINYGLTF_TARGET_ARRAY_BUFFER, {lo.x(), lo.y(), lo.z()}, {hi.x(), hi.y(), hi.z()});
  const int joints_acc = AddAccessor(model, joint_ids, TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT, TINYGLTF_TYPE_VEC4,
                                     num_vertices, TINYGLTF_TARGET_ARRAY_BUFFER);
  const int weights_acc = AddAccessor(model, weights, TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC4, num_vertices,
                                      TINYGLTF_TARGET_ARRAY_BUFFER);
  int index_acc[3];
  for (int g = 0; g < 3; ++g) {
    index_acc[g] = AddAccessor(model, indices[g], TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT, TINYGLTF_TYPE_SCALAR,
                               indices[g].size(), TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER);
  }
  // inverseBindMatrices: the inverse of each joint's rest world matrix, column-major.
  std::vector<float> ibm;
  for (int i = 0; i < n; ++i) {
    Eigen::Matrix4d world = Eigen::Matrix4d::Identity();
    world.block<3, 3>(0, 0) = world_rotation[i].toRotationMatrix();
    world.block<3, 1>(0, 3) = joints[i].world_position;
    const Eigen::Matrix4d inverse = world.inverse();
    for (int col = 0; col < 4; ++col) {
      for (int row = 0; row < 4; ++row) ibm.push_back(static_cast<float>(inverse(row, col)));
    }
  }
  const int ibm_acc = AddAccessor(model, ibm, TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_MAT4, n, 0);

  tinygltf::Mesh mesh;
  mesh.name = "demo_body";
  const char* material_names[3] = {"centre", "left", "right"};
  const std::vector<double> colours[3] = {{0.62, 0.62, 0.60, 1.0}, {0.25, 0.50, 0.90, 1.0}, {0.90, 0.35, 0.25, 1.0}};
  for (int g = 0; g < 3; ++g) {
    tinygltf::Material material;
    material.name = material_names[g];
    material.pbrMetallicRoughness.baseColorFactor = colours[g];
    material.pbrMetallicRoughness.metallicFactor = 0.0;
    model.materials.push_back(material);
    tinygltf::Primitive primitive;
    primitive.attributes["POSITION"] = pos_acc;
    primitive.attributes["JOINTS_0"] = joints_acc;
    primitive.attributes["WEIGHTS_0"] = weights_acc;
    primitive.indices = index_acc[g];
    primitive.material = g;
    primitive.mode = TINYGLTF_MODE_TRIANGLES;
    mesh.primitives.push_back(primitive);
  }
  model.meshes.push_back(mesh);

  tinygltf::Skin skin;
  skin.name = "demo_skin";
  skin.inverseBindMatrices = ibm_acc;
  skin.skeleton = 0;
  for (int i = 0; i < n; ++i) skin.joints.push_back(i);
  model.skins.push_back(skin);

  tinygltf::Node mesh_node;
  mesh_node.name = "demo_body";
  mesh_node.mesh = 0;
  mesh_node.skin = 0;
  model.nodes.push_back(mesh_node);
  scene.nodes = {0, n};
  model.scenes.push_back(scene);
  model.defaultScene = 0;

  tinygltf::TinyGLTF writer;
  std::ostringstream text;
  if (!writer.WriteGltfSceneToStream(&model, text, /*prettyPrint=*/true, /*writeBinary=*/false)) {
    std::fprintf(stderr, "bvhfit-gen rig: could not serialise the glTF\n");
    return 2;
  }
  if (Status s = WriteFileAtomic(out, text.str()); !s) {
    std::fprintf(stderr, "bvhfit-gen rig: %s\n", s.message().c_str());
    return 2;
  }
  std::printf("bvhfit-gen rig: wrote %s (%d joints, A-pose, non-aligned local axes, %zu vertices)\n", out.c_str(), n,
              num_vertices);
  return 0;
}

}  // namespace bvhfit::gen
