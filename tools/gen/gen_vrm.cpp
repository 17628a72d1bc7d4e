// bvhfit-gen vrm -o OUT.vrm: a VRM 1.0 avatar for the VRM Animation client check
// (tests/js/vrma_check.mjs): the whole VRM humanoid (torso with chest and upper chest,
// shoulders, five fingers of three bones, toes, no eyes or jaw) in the VRM T-pose (facing
// +Z, left = +X, arms along X, legs along -Y, fingers along the arm), metres, with
// proportions unlike any BVH here and NON-ALIGNED local axes (every node's rest world
// rotation pseudo-random, positions kept), so that an animation only plays right through
// the normalized humanoid the VRM libraries build. `VRMC_vrm` carries humanoid.humanBones
// and the required meta. Nodes only: no mesh (the check measures bones).
#include <tiny_gltf.h>

#include <cmath>
#include <cstdio>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "src/conventions.h"
#include "src/io.h"
#include "tools/gen/gen.h"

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

// Deterministic on every platform (no std distributions): Shoemake's uniform quaternion.
Quat PseudoRandomRotation(std::mt19937& rng) {
  auto uniform = [&rng]() { return (rng() + 0.5) / 4294967296.0; };
  const double u1 = uniform(), u2 = uniform(), u3 = uniform();
  const double a = std::sqrt(1 - u1), c = std::sqrt(u1);
  return Quat(c * std::cos(2 * kPi * u3), a * std::sin(2 * kPi * u2), a * std::cos(2 * kPi * u2),
              c * std::sin(2 * kPi * u3))
      .normalized();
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
  std::string out;
  for (size_t i = 0; i < args.size(); ++i) {
    if ((args[i] == "-o" || args[i] == "--output") && i + 1 < args.size()) {
      out = args[++i];
    } else {
      std::fprintf(stderr, "bvhfit-gen vrm: unknown argument '%s' (usage: bvhfit-gen vrm -o OUT.vrm)\n",
                   args[i].c_str());
      return 2;
    }
  }
  if (out.empty()) {
    std::fprintf(stderr, "usage: bvhfit-gen vrm -o OUT.vrm\n");
    return 2;
  }
  const std::vector<AvatarBone> bones = AvatarBones();
  const int n = static_cast<int>(bones.size());
  std::mt19937 rng(20261215);
  std::vector<Quat> world_rotation(n);
  for (int i = 0; i < n; ++i) world_rotation[i] = PseudoRandomRotation(rng);

  tinygltf::Model model;
  model.asset.version = "2.0";
  model.asset.generator = "bvhfit-gen vrm";
  for (int i = 0; i < n; ++i) {
    tinygltf::Node node;
    node.name = bones[i].label;
    const int p = bones[i].parent;
    const Quat parent_rotation = p < 0 ? Quat::Identity() : world_rotation[p];
    const Vec3 parent_position = p < 0 ? Vec3::Zero() : bones[p].world_position;
    const Quat local_rotation = (parent_rotation.conjugate() * world_rotation[i]).normalized();
    const Vec3 local_translation = parent_rotation.conjugate() * (bones[i].world_position - parent_position);
    node.rotation = {local_rotation.x(), local_rotation.y(), local_rotation.z(), local_rotation.w()};  // glTF: x,y,z,w
    node.translation = {local_translation.x(), local_translation.y(), local_translation.z()};
    model.nodes.push_back(node);
  }
  for (int i = 1; i < n; ++i) model.nodes[bones[i].parent].children.push_back(i);
  tinygltf::Scene scene;
  scene.name = "avatar";
  scene.nodes = {0};
  model.scenes.push_back(scene);
  model.defaultScene = 0;
  model.extensionsUsed.push_back("VRMC_vrm");
  model.extensions["VRMC_vrm"] = VrmExtension(bones);

  tinygltf::TinyGLTF writer;
  std::ostringstream bytes;
  if (!writer.WriteGltfSceneToStream(&model, bytes, /*prettyPrint=*/false, /*writeBinary=*/true)) {
    std::fprintf(stderr, "bvhfit-gen vrm: could not serialise the VRM\n");
    return 2;
  }
  if (Status s = WriteFileAtomic(out, bytes.str()); !s) {
    std::fprintf(stderr, "bvhfit-gen vrm: %s\n", s.message().c_str());
    return 2;
  }
  std::printf("bvhfit-gen vrm: wrote %s (VRM 1.0, %d humanoid bones, T-pose, non-aligned local axes)\n", out.c_str(),
              n);
  return 0;
}

}  // namespace bvhfit::gen
