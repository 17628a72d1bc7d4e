// Hints a loaded rig carries for the mapping: humanoid labels and skin membership.
#include <algorithm>
#include <cctype>
#include <string>

#include "heuristics/mapping.h"

namespace bvhfit {

SkeletonHints HintsFromRig(const Rig& rig) {
  SkeletonHints hints;
  if (rig.format == "gltf" || rig.format == "assimp") hints.is_skin_joint = rig.is_skin_joint;
  bool any = false;
  for (const std::string& label : rig.humanoid_label) any = any || !label.empty();
  if (any) {
    hints.humanoid_label = rig.humanoid_label;
    hints.label_source = rig.humanoid_label_source;
  }
  return hints;
}

BodyParts BodyPartsOf(const Skeleton& skeleton, const SkeletonRoles& roles) {
  BodyParts parts;
  const int hips = roles.Find("Hips");
  if (hips < 0) return parts;
  // The child of the hips on the way down to joint j, -1 when j is not below the hips.
  auto child_toward = [&](int j) {
    if (j < 0 || j == hips) return -1;
    int c = j;
    while (c != kNoParent && skeleton.parents[c] != hips) c = skeleton.parents[c];
    return c;
  };
  int upper = -1;
  for (const char* role : {"Head", "Neck", "UpperChest", "Chest", "Spine"}) {
    upper = child_toward(roles.Find(role));
    if (upper >= 0) break;
  }
  if (upper < 0) return parts;
  for (const char* side : {"Left", "Right"}) {
    for (const char* part : {"UpperLeg", "LowerLeg", "Foot"}) {
      const int leg = child_toward(roles.Find(std::string(side) + part));
      if (leg < 0) continue;
      if (leg != upper && std::find(parts.legs.begin(), parts.legs.end(), leg) == parts.legs.end()) {
        parts.legs.push_back(leg);
      }
      break;
    }
  }
  if (parts.legs.empty()) return parts;
  parts.pelvis = hips;
  parts.upper = upper;
  return parts;
}

std::string RoleOfVrmLabel(const std::string& label, const std::string& label_source) {
  if (label.empty()) return "";
  std::string role = label;
  role[0] = static_cast<char>(std::toupper(static_cast<unsigned char>(role[0])));
  // VRM 0.x counts the thumb from one joint further in than VRM 1.0 and Godot's profile.
  if (label_source == "VRM 0.x") {
    for (const char* side : {"Left", "Right"}) {
      const std::string s = side;
      if (role == s + "ThumbProximal") role = s + "ThumbMetacarpal";
      else if (role == s + "ThumbIntermediate") role = s + "ThumbProximal";
    }
  }
  return HumanoidRoleIndex(role) >= 0 ? role : "";
}

}  // namespace bvhfit
