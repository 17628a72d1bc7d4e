#include "src/rig_labels.h"

#include <map>
#include <vector>

#include <fmt/format.h>
#include <tiny_gltf.h>

namespace bvhfit {
namespace {

// (bone name, node index) as the file lists them; node -1 when it is not an integer.
struct Label {
  std::string bone;
  int node = -1;
};

int NodeOf(const tinygltf::Value& entry) {
  if (!entry.IsObject() || !entry.Has("node")) return -1;
  const tinygltf::Value& node = entry.Get("node");
  if (!node.IsNumber()) return -1;
  const double d = node.GetNumberAsDouble();
  return d >= 0 && d < 1e9 && d == static_cast<int>(d) ? static_cast<int>(d) : -1;
}

bool ReadVrm0(const tinygltf::Value& vrm, const std::string& path, std::vector<Label>* out, Rig* rig) {
  if (!vrm.IsObject() || !vrm.Has("humanoid")) return false;
  const tinygltf::Value& humanoid = vrm.Get("humanoid");
  if (!humanoid.IsObject() || !humanoid.Has("humanBones")) return false;
  const tinygltf::Value& bones = humanoid.Get("humanBones");
  if (!bones.IsArray()) {
    rig->warnings.push_back(fmt::format("{}: extensions.VRM.humanoid.humanBones: expected an array; labels ignored", path));
    return false;
  }
  for (size_t i = 0; i < bones.ArrayLen(); ++i) {
    const tinygltf::Value& entry = bones.Get(static_cast<int>(i));
    const int node = NodeOf(entry);
    if (node < 0 || !entry.Has("bone") || !entry.Get("bone").IsString()) {
      rig->warnings.push_back(fmt::format(
          "{}: extensions.VRM.humanoid.humanBones[{}]: expected {{\"bone\": name, \"node\": index}}; skipped", path, i));
      continue;
    }
    out->push_back({entry.Get("bone").Get<std::string>(), node});
  }
  return true;
}

bool ReadVrm1(const tinygltf::Value& vrm, const std::string& path, std::vector<Label>* out, Rig* rig) {
  if (!vrm.IsObject() || !vrm.Has("humanoid")) return false;
  const tinygltf::Value& humanoid = vrm.Get("humanoid");
  if (!humanoid.IsObject() || !humanoid.Has("humanBones")) return false;
  const tinygltf::Value& bones = humanoid.Get("humanBones");
  if (!bones.IsObject()) {
    rig->warnings.push_back(
        fmt::format("{}: extensions.VRMC_vrm.humanoid.humanBones: expected an object; labels ignored", path));
    return false;
  }
  for (const std::string& bone : bones.Keys()) {
    const int node = NodeOf(bones.Get(bone));
    if (node < 0) {
      rig->warnings.push_back(fmt::format(
          "{}: extensions.VRMC_vrm.humanoid.humanBones.{}: expected {{\"node\": index}}; skipped", path, bone));
      continue;
    }
    out->push_back({bone, node});
  }
  return true;
}

}  // namespace

void ReadHumanoidLabels(const tinygltf::Model& model, const std::string& path, Rig* rig) {
  std::vector<Label> labels;
  std::string source;
  // VRM 1.0 first: a file converted from 0.x may keep both, and 1.0 is the newer truth.
  const auto v1 = model.extensions.find("VRMC_vrm");
  const auto v0 = model.extensions.find("VRM");
  if (v1 != model.extensions.end() && ReadVrm1(v1->second, path, &labels, rig)) {
    source = "VRM 1.0";
  } else if (v0 != model.extensions.end() && ReadVrm0(v0->second, path, &labels, rig)) {
    source = "VRM 0.x";
  }
  if (labels.empty()) return;
  std::map<int, int> joint_of_node;
  for (size_t i = 0; i < rig->gltf_node.size(); ++i) joint_of_node[rig->gltf_node[i]] = static_cast<int>(i);
  std::vector<std::string> per_joint(rig->gltf_node.size());
  bool any = false;
  for (const Label& l : labels) {
    const auto it = joint_of_node.find(l.node);
    if (it == joint_of_node.end()) {
      rig->warnings.push_back(fmt::format("{}: {} label '{}' names node {}, which is not a joint of the rig (or above "
                                          "one); skipped",
                                          path, source, l.bone, l.node));
      continue;
    }
    if (!per_joint[it->second].empty()) {
      rig->warnings.push_back(fmt::format("{}: {} labels node {} twice ('{}' and '{}'); kept '{}'", path, source, l.node,
                                          per_joint[it->second], l.bone, per_joint[it->second]));
      continue;
    }
    per_joint[it->second] = l.bone;
    any = true;
  }
  if (!any) return;
  rig->humanoid_label = std::move(per_joint);
  rig->humanoid_label_source = source;
}

}  // namespace bvhfit
