// bvhfit-gen vrm [--minimal] -o OUT.vrm: a VRM 1.0 avatar for the VRM Animation client check
// (tests/js/vrma_check.mjs): the whole VRM humanoid (torso with chest and upper chest,
// shoulders, five fingers of three bones, toes, no eyes or jaw) in the VRM T-pose (facing
// +Z, left = +X, arms along X, legs along -Y, fingers along the arm), metres, with
// proportions unlike any BVH here and NON-ALIGNED local axes (every node's rest world
// rotation pseudo-random, positions kept), so that an animation only plays right through
// the normalized humanoid the VRM libraries build. --minimal keeps only the bones VRM
// requires and the neck (no chest, upper chest, shoulders, fingers or toes), as many
// avatars are made. `VRMC_vrm` carries humanoid.humanBones
// and the required meta. A skin over every bone and a thin triangle per bone (weighted
// fully to it) make it a skinned VRM that every bvhfit command loads as a rig.
#include <tiny_gltf.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

#include "src/conventions.h"
#include "tools/gen/gen.h"
#include "tools/gen/gen_gltf.h"

namespace bvhfit::gen {
namespace {

struct AvatarBone {
  std::string label;  // VRM 1.0 humanoid bone name, also the node name
  int parent;
  Vec3 world_position;  // metres, T-pose
};

std::vector<AvatarBone> AvatarBones() {
  std::vector<AvatarBone> b = {
      {"hips", -1, {0, 0.92, 0.01}},      {"spine", 0, {0, 1.03, 0.01}},    {"chest", 1, {0, 1.17, 0.01}},
      {"upperChest", 2, {0, 1.30, 0.01}}, {"neck", 3, {0, 1.44, 0.01}},     {"head", 4, {0, 1.53, 0.01}},
  };
  for (int side = 0; side < 2; ++side) {
    const double x = side == 0 ? 1.0 : -1.0;
    const std::string s = side == 0 ? "left" : "right";
    const int base = static_cast<int>(b.size());
    const double y = 1.40, z = 0.0;
    b.push_back({s + "Shoulder", 3, {0.03 * x, y, z}});
    b.push_back({s + "UpperArm", base, {0.15 * x, y, z}});
    b.push_back({s + "LowerArm", base + 1, {0.42 * x, y, z}});
    b.push_back({s + "Hand", base + 2, {0.66 * x, y, z}});
    const int hand = base + 3;
    const int thumb = static_cast<int>(b.size());
    b.push_back({s + "ThumbMetacarpal", hand, {0.68 * x, y - 0.01, 0.03}});
    b.push_back({s + "ThumbProximal", thumb, {0.71 * x, y - 0.01, 0.05}});
    b.push_back({s + "ThumbDistal", thumb + 1, {0.73 * x, y - 0.01, 0.07}});
    const char* fingers[] = {"Index", "Middle", "Ring", "Little"};
    const double finger_z[] = {0.02, 0.0, -0.02, -0.04};  // the middle finger on the hand's axis
    for (int f = 0; f < 4; ++f) {
      const int first = static_cast<int>(b.size());
      const std::string name = s + fingers[f];
      b.push_back({name + "Proximal", hand, {0.75 * x, y, finger_z[f]}});
      b.push_back({name + "Intermediate", first, {0.79 * x, y, finger_z[f]}});
      b.push_back({name + "Distal", first + 1, {0.82 * x, y, finger_z[f]}});
    }
  }
  for (int side = 0; side < 2; ++side) {
    const double x = side == 0 ? 1.0 : -1.0;
    const std::string s = side == 0 ? "left" : "right";
    const int base = static_cast<int>(b.size());
    b.push_back({s + "UpperLeg", 0, {0.08 * x, 0.87, 0.01}});
    b.push_back({s + "LowerLeg", base, {0.08 * x, 0.48, 0.01}});
    b.push_back({s + "Foot", base + 1, {0.08 * x, 0.07, 0.01}});
    b.push_back({s + "Toes", base + 2, {0.08 * x, 0.01, 0.13}});
  }
  return b;
}

// The bones VRM requires plus the neck, each under its nearest kept ancestor.
std::vector<AvatarBone> MinimalBones(const std::vector<AvatarBone>& all) {
  const std::vector<std::string> kept = {"hips",          "spine",         "neck",          "head",
                                         "leftUpperArm",  "leftLowerArm",  "leftHand",      "rightUpperArm",
                                         "rightLowerArm", "rightHand",     "leftUpperLeg",  "leftLowerLeg",
                                         "leftFoot",      "rightUpperLeg", "rightLowerLeg", "rightFoot"};
  std::vector<int> index(all.size(), -1);
  std::vector<AvatarBone> out;
  for (size_t i = 0; i < all.size(); ++i) {
    if (std::find(kept.begin(), kept.end(), all[i].label) == kept.end()) continue;
    int p = all[i].parent;
    while (p >= 0 && index[p] < 0) p = all[p].parent;
    index[i] = static_cast<int>(out.size());
    out.push_back({all[i].label, p < 0 ? -1 : index[p], all[i].world_position});
  }
  return out;
}

// A skin over bones 0..n-1 (bind pose = the T-pose) and one thin triangle per bone, from
// it toward its first child (or up a little at a leaf), on a mesh node at the scene root.
void AddSkinnedMesh(const std::vector<AvatarBone>& bones, const JointLayout& layout, tinygltf::Model* model) {
  const int n = static_cast<int>(bones.size());
  SkinnedVertices vertices;
  std::vector<std::uint16_t> indices;
  for (int i = 0; i < n; ++i) {
    Vec3 end = bones[i].world_position + Vec3(0, 0.03, 0);
    for (int c = i + 1; c < n; ++c) {
      if (bones[c].parent == i) {
        end = bones[c].world_position;
        break;
      }
    }
    const Vec3 a = bones[i].world_position;
    for (const Vec3& p : {a, end, Vec3(a + Vec3(0, 0, 0.02))}) {
      vertices.Add(p, i);
      indices.push_back(static_cast<std::uint16_t>(indices.size()));
    }
  }
  tinygltf::Primitive primitive = SkinnedPrimitive(vertices, model);
  primitive.indices = AddAccessor(model, indices, TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT, TINYGLTF_TYPE_SCALAR,
                                  indices.size(), TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER);
  tinygltf::Mesh mesh;
  mesh.name = "avatar_body";
  mesh.primitives.push_back(primitive);
  model->meshes.push_back(mesh);
  AddSkin("avatar_skin", layout, model);
  tinygltf::Node node;
  node.name = "avatar_body";
  node.mesh = 0;
  node.skin = 0;
  model->nodes.push_back(node);
}

tinygltf::Value VrmExtension(const std::vector<AvatarBone>& bones) {
  using Object = tinygltf::Value::Object;
  Object human_bones;
  for (size_t i = 0; i < bones.size(); ++i) {
    human_bones[bones[i].label] = tinygltf::Value(Object{{"node", tinygltf::Value(static_cast<int>(i))}});
  }
  const Object meta = {
      {"name", tinygltf::Value(std::string("bvhfit test avatar"))},
      {"authors", tinygltf::Value(tinygltf::Value::Array{tinygltf::Value(std::string("bvhfit-gen"))})},
      {"licenseUrl", tinygltf::Value(std::string("https://vrm.dev/licenses/1.0/"))},
  };
  return tinygltf::Value(Object{{"specVersion", tinygltf::Value(std::string("1.0"))},
                                {"meta", tinygltf::Value(meta)},
                                {"humanoid", tinygltf::Value(Object{{"humanBones", tinygltf::Value(human_bones)}})}});
}

}  // namespace

int GenVrm(const Args& args) {
  const char* usage = "bvhfit-gen vrm [--minimal] -o OUT.vrm";
  std::string out;
  std::vector<bool> flags;
  if (!ParseOutputArgs(args, "vrm", usage, {"--minimal"}, &out, &flags)) return 2;
  const std::vector<AvatarBone> bones = flags[0] ? MinimalBones(AvatarBones()) : AvatarBones();
  std::mt19937 rng(20261215);
  JointLayout layout;
  for (const AvatarBone& b : bones) layout.Add(b.label, b.parent, b.world_position, PseudoRandomRotation(rng));
  const int n = layout.size();
  tinygltf::Model model = NewModel("bvhfit-gen vrm");
  AddJointNodes(layout, &model);
  AddSkinnedMesh(bones, layout, &model);
  AddDefaultScene("avatar", {0, n}, &model);
  model.extensionsUsed.push_back("VRMC_vrm");
  model.extensions["VRMC_vrm"] = VrmExtension(bones);
  if (!WriteModel(&model, /*binary=*/true, out, "vrm", "VRM")) return 2;
  std::printf("bvhfit-gen vrm: wrote %s (VRM 1.0, %d humanoid bones, T-pose, non-aligned local axes)\n", out.c_str(),
              n);
  return 0;
}

}  // namespace bvhfit::gen
