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
#include <cstdint>
#include <random>
#include <string>
#include <vector>

#include "src/conventions.h"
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

// Thicker boxes for the torso and the legs, so `render --mesh` shows a body.
double BoxHalfWidth(const std::string& name) {
  if (name == "pelvis" || name.rfind("spine", 0) == 0) return 0.09;
  if (name == "head") return 0.08;
  if (name.rfind("thigh", 0) == 0) return 0.06;
  if (name.rfind("calf", 0) == 0 || name.rfind("foot", 0) == 0) return 0.045;
  if (name.rfind("neck", 0) == 0 || name.rfind("upperarm", 0) == 0) return 0.04;
  return 0.03;
}

// The primitive a joint's box goes into: 0 centre, 1 left (`_l`), 2 right (`_r`).
int SideGroup(const std::string& name) {
  if (name.size() > 2 && name.compare(name.size() - 2, 2, "_l") == 0) return 1;
  if (name.size() > 2 && name.compare(name.size() - 2, 2, "_r") == 0) return 2;
  return 0;
}

// The boxes' vertices and, per side group, their triangle indices.
struct BoxMesh {
  SkinnedVertices vertices;
  std::vector<std::uint16_t> indices[3];  // centre, left, right
};

// A box from `a` to `b`, `half_width` each side, fully weighted to `joint`: 8 corners and 12
// triangles wound counter-clockwise seen from outside (glTF's front faces).
void AddBox(int joint, const Vec3& a, const Vec3& b, double half_width, int group, BoxMesh* mesh) {
  const Vec3 axis = (b - a).normalized();
  const Vec3 helper = std::abs(axis.y()) < 0.9 ? Vec3::UnitY() : Vec3::UnitX();
  const Vec3 u = axis.cross(helper).normalized() * half_width, v = axis.cross(u).normalized() * half_width;
  const std::uint16_t first = static_cast<std::uint16_t>(mesh->vertices.size());
  Vec3 corners[8];
  for (int corner = 0; corner < 8; ++corner) {
    corners[corner] = ((corner & 1) ? b : a) + ((corner & 2) ? u : -u) + ((corner & 4) ? v : -v);
    mesh->vertices.Add(corners[corner], joint);
  }
  const Vec3 centre = 0.5 * (a + b);
  const int faces[12][3] = {{0, 1, 3}, {0, 3, 2}, {4, 6, 7}, {4, 7, 5}, {0, 4, 5}, {0, 5, 1},
                            {2, 3, 7}, {2, 7, 6}, {0, 2, 6}, {0, 6, 4}, {1, 5, 7}, {1, 7, 3}};
  for (const auto& f : faces) {
    const Vec3 normal = (corners[f[1]] - corners[f[0]]).cross(corners[f[2]] - corners[f[0]]);
    const bool outward = normal.dot(corners[f[0]] - centre) > 0;
    const int order[3] = {f[0], outward ? f[1] : f[2], outward ? f[2] : f[1]};
    for (int k : order) mesh->indices[group].push_back(static_cast<std::uint16_t>(first + k));
  }
}

// One box per joint but the root, along the segment to its first child (or a small cube at
// a leaf), in the bind pose.
BoxMesh DemoBoxes(const std::vector<JointSpec>& joints) {
  const int n = static_cast<int>(joints.size());
  BoxMesh mesh;
  for (int i = 1; i < n; ++i) {
    int child = -1;
    for (int c = i + 1; c < n && child < 0; ++c) {
      if (joints[c].parent == i) child = c;
    }
    const Vec3 a = joints[i].world_position;
    const Vec3 b = child >= 0 ? joints[child].world_position
                              : a + (joints[i].name == "head" ? Vec3(0, 0.2, 0.02) : Vec3(0, 0.05, 0.03));
    AddBox(i, a, b, BoxHalfWidth(joints[i].name), SideGroup(joints[i].name), &mesh);
  }
  return mesh;
}

// The boxes as one mesh of three primitives (left, right and centre parts in the stick
// colours of tools/render, sharing one vertex set), the skin, and the node showing them.
void AddDemoBody(const BoxMesh& boxes, const JointLayout& layout, tinygltf::Model* model) {
  const tinygltf::Primitive shared = SkinnedPrimitive(boxes.vertices, model);
  int index_acc[3];
  for (int g = 0; g < 3; ++g) {
    index_acc[g] = AddAccessor(model, boxes.indices[g], TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT, TINYGLTF_TYPE_SCALAR,
                               boxes.indices[g].size(), TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER);
  }
  AddSkin("demo_skin", layout, model);
  tinygltf::Mesh mesh;
  mesh.name = "demo_body";
  const char* material_names[3] = {"centre", "left", "right"};
  const std::vector<double> colours[3] = {{0.62, 0.62, 0.60, 1.0}, {0.25, 0.50, 0.90, 1.0}, {0.90, 0.35, 0.25, 1.0}};
  for (int g = 0; g < 3; ++g) {
    tinygltf::Material material;
    material.name = material_names[g];
    material.pbrMetallicRoughness.baseColorFactor = colours[g];
    material.pbrMetallicRoughness.metallicFactor = 0.0;
    model->materials.push_back(material);
    tinygltf::Primitive primitive = shared;
    primitive.indices = index_acc[g];
    primitive.material = g;
    mesh.primitives.push_back(primitive);
  }
  model->meshes.push_back(mesh);
  tinygltf::Node mesh_node;
  mesh_node.name = "demo_body";
  mesh_node.mesh = 0;
  mesh_node.skin = 0;
  model->nodes.push_back(mesh_node);
}

}  // namespace

int GenRig(const Args& args) {
  const char* usage = "bvhfit-gen rig -o OUT.gltf";
  std::string out;
  if (!ParseOutputArgs(args, "rig", usage, {}, &out)) return 2;
  const std::vector<JointSpec> joints = DemoJoints();
  std::mt19937 rng(20081214);
  JointLayout layout;
  for (const JointSpec& j : joints) {
    layout.Add(j.name, j.parent, j.world_position, j.parent < 0 ? Quat::Identity() : PseudoRandomRotation(rng));
  }
  const int n = layout.size();
  tinygltf::Model model = NewModel("bvhfit-gen rig");
  AddJointNodes(layout, &model);
  const BoxMesh boxes = DemoBoxes(joints);
  AddDemoBody(boxes, layout, &model);
  AddDefaultScene("demo_rig", {0, n}, &model);
  if (!WriteModel(&model, /*binary=*/false, out, "rig", "glTF")) return 2;
  std::printf("bvhfit-gen rig: wrote %s (%d joints, A-pose, non-aligned local axes, %zu vertices)\n", out.c_str(), n,
              boxes.vertices.size());
  return 0;
}

}  // namespace bvhfit::gen
