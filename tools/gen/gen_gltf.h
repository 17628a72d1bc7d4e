// glTF pieces the generators of tools/gen share.
#pragma once

#include <cstring>
#include <random>
#include <string>
#include <vector>

#include <tiny_gltf.h>

#include "src/conventions.h"
#include "tools/gen/gen.h"

namespace bvhfit::gen {

// A node named `name` whose local TRS puts it at `world_rotation` / `world_position` under
// a parent at `parent_rotation` / `parent_position` (a root: identity and the origin).
// The generators lay skeletons out in world space; glTF stores parent_from_node.
inline tinygltf::Node NodeFromWorld(const std::string& name, const Quat& parent_rotation, const Vec3& parent_position,
                                    const Quat& world_rotation, const Vec3& world_position) {
  tinygltf::Node node;
  node.name = name;
  const Quat local_rotation = (parent_rotation.conjugate() * world_rotation).normalized();
  const Vec3 local_translation = parent_rotation.conjugate() * (world_position - parent_position);
  node.rotation = {local_rotation.x(), local_rotation.y(), local_rotation.z(), local_rotation.w()};  // glTF: x,y,z,w
  node.translation = {local_translation.x(), local_translation.y(), local_translation.z()};
  return node;
}

// A skeleton laid out in world space, parents before children (-1: a root).
struct JointLayout {
  std::vector<std::string> names;
  std::vector<int> parents;
  std::vector<Quat> world_rotation;  // rest (bind) pose
  std::vector<Vec3> world_position;  // metres, rest (bind) pose
  void Add(const std::string& name, int parent, const Vec3& position, const Quat& rotation);
  int size() const { return static_cast<int>(names.size()); }
};

// A glTF 2.0 model made by `generator` ("bvhfit-gen rig"), with one empty buffer.
tinygltf::Model NewModel(const std::string& generator);

// One node per joint at its world rest pose, with the children lists filled; joint i is
// node i of a model that has no nodes yet.
void AddJointNodes(const JointLayout& layout, tinygltf::Model* model);

// The model's default scene, named `name`, with `nodes` at its root.
void AddDefaultScene(const std::string& name, const std::vector<int>& nodes, tinygltf::Model* model);

// Deterministic, far from identity, the same on every platform (no std distributions,
// whose output the standard leaves to the implementation): Shoemake's uniform quaternion.
Quat PseudoRandomRotation(std::mt19937& rng);

// Appends `data` to buffers[0] (4-byte aligned) with a buffer view (`target` 0: none) and
// an accessor of `count` elements; returns the accessor's index.
template <typename T>
int AddAccessor(tinygltf::Model* model, const std::vector<T>& data, int component_type, int type, size_t count,
                int target, const std::vector<double>& min = {}, const std::vector<double>& max = {}) {
  tinygltf::Buffer& buffer = model->buffers[0];
  while (buffer.data.size() % 4 != 0) buffer.data.push_back(0);
  tinygltf::BufferView view;
  view.buffer = 0;
  view.byteOffset = buffer.data.size();
  view.byteLength = data.size() * sizeof(T);
  if (target) view.target = target;
  buffer.data.resize(view.byteOffset + view.byteLength);
  std::memcpy(buffer.data.data() + view.byteOffset, data.data(), view.byteLength);
  model->bufferViews.push_back(view);
  tinygltf::Accessor accessor;
  accessor.bufferView = static_cast<int>(model->bufferViews.size()) - 1;
  accessor.componentType = component_type;
  accessor.type = type;
  accessor.count = count;
  accessor.minValues = min;
  accessor.maxValues = max;
  model->accessors.push_back(accessor);
  return static_cast<int>(model->accessors.size()) - 1;
}

// The skinned vertices every generator writes: each vertex weighted fully to one joint.
struct SkinnedVertices {
  std::vector<float> positions;         // x, y, z per vertex, metres, bind pose
  std::vector<std::uint16_t> joints;    // JOINTS_0, 4 per vertex
  std::vector<float> weights;           // WEIGHTS_0, 4 per vertex
  Vec3 lo = Vec3::Constant(1e9), hi = Vec3::Constant(-1e9);  // POSITION min / max (as float)
  void Add(const Vec3& p, int joint);
  size_t size() const { return positions.size() / 3; }
};

// A primitive's POSITION, JOINTS_0 and WEIGHTS_0 attributes from `vertices`, mode triangles.
tinygltf::Primitive SkinnedPrimitive(const SkinnedVertices& vertices, tinygltf::Model* model);

// A skin named `name` over the layout's joints (nodes 0..n-1) whose inverse bind matrices
// are the inverses of each joint's rest world matrix; appended to model->skins.
void AddSkin(const std::string& name, const JointLayout& layout, tinygltf::Model* model);

// `-o OUT` / `--output OUT` and the generator's own flags (each set in `flags_given`);
// anything else, or no output, prints `usage` (with `generator`'s name) and returns false.
bool ParseOutputArgs(const Args& args, const char* generator, const char* usage, const std::vector<std::string>& flags,
                     std::string* out, std::vector<bool>* flags_given = nullptr);

// Serialises `model` (GLB when `binary`, else pretty-printed glTF JSON) into `out`
// atomically; false after printing why (as `generator`).
bool WriteModel(tinygltf::Model* model, bool binary, const std::string& out, const char* generator,
                const char* what);

}  // namespace bvhfit::gen
