#include <string>
#include <vector>

#include "heuristics/mapping.h"

namespace bvhfit {

const std::vector<HumanoidRole>& HumanoidProfile() {
  static const std::vector<HumanoidRole> kProfile = [] {
    std::vector<HumanoidRole> p = {
        {"Root", ""},       {"Hips", "Root"},       {"Spine", "Hips"}, {"Chest", "Spine"},
        {"UpperChest", "Chest"}, {"Neck", "UpperChest"}, {"Head", "Neck"}, {"LeftEye", "Head"},
        {"RightEye", "Head"}, {"Jaw", "Head"},
    };
    for (const char* side : {"Left", "Right"}) {
      const std::string s = side;
      p.push_back({s + "Shoulder", "UpperChest"});
      p.push_back({s + "UpperArm", s + "Shoulder"});
      p.push_back({s + "LowerArm", s + "UpperArm"});
      p.push_back({s + "Hand", s + "LowerArm"});
      p.push_back({s + "ThumbMetacarpal", s + "Hand"});
      p.push_back({s + "ThumbProximal", s + "ThumbMetacarpal"});
      p.push_back({s + "ThumbDistal", s + "ThumbProximal"});
      for (const char* finger : {"Index", "Middle", "Ring", "Little"}) {
        const std::string f = s + finger;
        p.push_back({f + "Proximal", s + "Hand"});
        p.push_back({f + "Intermediate", f + "Proximal"});
        p.push_back({f + "Distal", f + "Intermediate"});
      }
    }
    for (const char* side : {"Left", "Right"}) {
      const std::string s = side;
      p.push_back({s + "UpperLeg", "Hips"});
      p.push_back({s + "LowerLeg", s + "UpperLeg"});
      p.push_back({s + "Foot", s + "LowerLeg"});
      p.push_back({s + "Toes", s + "Foot"});
    }
    return p;
  }();
  return kProfile;
}

int HumanoidRoleIndex(const std::string& role) {
  const std::vector<HumanoidRole>& p = HumanoidProfile();
  for (size_t i = 0; i < p.size(); ++i) {
    if (p[i].name == role) return static_cast<int>(i);
  }
  return -1;
}

}  // namespace bvhfit
