// Mapping on rigs "from the wild", one generated class per way real rigs break name
// matching: skeleton-wide affixes, names that say nothing, joint-named bones, IK and
// control nodes, short sided names, VRM humanoid labels (0.x and 1.0, and labels
// that contradict the names), CMU's zero-length Neck and LFingers.
//
// Every rig is made here from one standing humanoid template (Y up, facing +Z, the
// character's left at +X, metres) by giving its joints the names of a convention;
// glTF rigs are written as JSON and loaded through LoadRig like any user file. A rig
// is right when every core role (hips, spine, chest, neck, head, shoulders, upper and
// lower arms, hands, upper and lower legs, feet, toes) sits on the joint the
// template put there.
#include <cstdint>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <gtest/gtest.h>

#include "heuristics/bone_names.h"
#include "heuristics/mapping.h"
#include "src/rig.h"
#include "tests/test_util.h"

namespace bvhfit {
namespace {

using ::bvhfit::testing::TempDir;
using ::bvhfit::testing::WriteFile;

struct TemplateJoint {
  std::string role;    // profile role, or "Neck1"/"Extra..." for joints without one
  std::string parent;  // role of the parent, "" for the root
  Vec3 position;       // rest world position
};

// The template: a standing figure with a three-joint spine, clavicles and toes.
std::vector<TemplateJoint> HumanoidTemplate() {
  std::vector<TemplateJoint> t = {
      {"Hips", "", {0, 1.0, 0}},           {"Spine", "Hips", {0, 1.1, 0}},
      {"Chest", "Spine", {0, 1.25, 0}},    {"UpperChest", "Chest", {0, 1.4, 0}},
      {"Neck", "UpperChest", {0, 1.5, 0}}, {"Head", "Neck", {0, 1.62, 0.01}},
  };
  for (int s = 0; s < 2; ++s) {
    const std::string side = s == 0 ? "Left" : "Right";
    const double x = s == 0 ? 1.0 : -1.0;
    t.push_back({side + "Shoulder", "UpperChest", {0.04 * x, 1.45, 0}});
    t.push_back({side + "UpperArm", side + "Shoulder", {0.18 * x, 1.45, 0}});
    t.push_back({side + "LowerArm", side + "UpperArm", {0.45 * x, 1.45, 0}});
    t.push_back({side + "Hand", side + "LowerArm", {0.70 * x, 1.45, 0}});
    t.push_back({side + "MiddleProximal", side + "Hand", {0.80 * x, 1.45, 0}});
    t.push_back({side + "UpperLeg", "Hips", {0.1 * x, 0.95, 0}});
    t.push_back({side + "LowerLeg", side + "UpperLeg", {0.1 * x, 0.52, 0.01}});
    t.push_back({side + "Foot", side + "LowerLeg", {0.1 * x, 0.08, 0}});
    t.push_back({side + "Toes", side + "Foot", {0.1 * x, 0.02, 0.13}});
  }
  return t;
}

const std::vector<std::string>& CoreRoles() {
  static const std::vector<std::string> roles = [] {
    std::vector<std::string> r = {"Hips", "Spine", "Chest", "Neck", "Head"};
    for (const char* side : {"Left", "Right"}) {
      for (const char* part : {"Shoulder", "UpperArm", "LowerArm", "Hand", "UpperLeg", "LowerLeg", "Foot", "Toes"}) {
        r.push_back(std::string(side) + part);
      }
    }
    return r;
  }();
  return roles;
}

// A node added to a generated rig (a control, an IK target): its name, the template
// role (or extra name) it hangs from, where it sits, and whether it is a skin joint.
struct ExtraNode {
  std::string name;
  std::string parent;  // template role, an earlier extra's name, or "" for a new root
  Vec3 position;
  bool skin_joint = true;
  std::string above;   // template role this node is inserted above (its parent instead)
};

struct GeneratedRig {
  Skeleton skeleton;
  SkeletonHints hints;
  std::map<std::string, int> joint_of_role;  // template role -> joint index
};

// Names every template joint with `name(role)` and adds `extras`; depth-first order.
GeneratedRig Generate(const std::function<std::string(const std::string&)>& name,
                      const std::vector<ExtraNode>& extras = {}) {
  struct Node {
    std::string key, name, parent;
    Vec3 position;
    bool skin;
  };
  std::vector<Node> nodes;
  std::map<std::string, std::string> parent_override;  // role -> extra inserted above it
  for (const ExtraNode& e : extras) {
    if (!e.above.empty()) parent_override[e.above] = e.name;
  }
  for (const TemplateJoint& j : HumanoidTemplate()) {
    const auto it = parent_override.find(j.role);
    nodes.push_back({j.role, name(j.role), it != parent_override.end() ? it->second : j.parent, j.position, true});
  }
  for (const ExtraNode& e : extras) nodes.push_back({e.name, e.name, e.parent, e.position, e.skin_joint});
  GeneratedRig out;
  std::map<std::string, int> index;
  std::map<std::string, Vec3> world;
  std::function<void(const std::string&, int)> add = [&](const std::string& parent_key, int parent_index) {
    for (const Node& n : nodes) {
      if (n.parent != parent_key) continue;
      const Vec3 parent_position = parent_index < 0 ? Vec3::Zero() : world[parent_key];
      Transform local;
      local.translation = n.position - parent_position;
      const int j = out.skeleton.Add(n.name, parent_index, local);
      index[n.key] = j;
      world[n.key] = n.position;
      out.hints.is_skin_joint.push_back(n.skin);
      add(n.key, j);
    }
  };
  add("", -1);
  for (const TemplateJoint& j : HumanoidTemplate()) out.joint_of_role[j.role] = index[j.role];
  return out;
}

// Core roles right over every generated rig of this binary; printed (and held to the
// issue's 98%) when the tests end.
struct Tally {
  int right = 0, total = 0;
};
Tally& Accuracy() {
  static Tally tally;
  return tally;
}
class AccuracyReport : public ::testing::Environment {
 public:
  void TearDown() override {
    const Tally& t = Accuracy();
    if (t.total == 0) return;
    std::printf("core roles right over the generated rig classes: %d / %d (%.1f%%)\n", t.right, t.total,
                100.0 * t.right / t.total);
    EXPECT_GE(100 * t.right, 98 * t.total);
  }
};
::testing::Environment* const kAccuracyReport = ::testing::AddGlobalTestEnvironment(new AccuracyReport);

// Core roles the analysis got right, and a message listing the wrong ones.
int CoreRolesRight(const GeneratedRig& rig, const SkeletonRoles& roles, std::string* wrong) {
  int right = 0;
  for (const std::string& role : CoreRoles()) {
    const int want = rig.joint_of_role.at(role);
    const int got = roles.Find(role);
    if (got == want) {
      ++right;
    } else {
      *wrong += fmt::format("  {}: want '{}', got '{}' ({})\n", role, rig.skeleton.names[want],
                            got < 0 ? "none" : rig.skeleton.names[got], roles.reason[want]);
    }
  }
  return right;
}

void ExpectAllCoreRoles(const std::string& what, const GeneratedRig& rig, bool use_hints = true) {
  const SkeletonRoles roles = AnalyseSkeleton(rig.skeleton, use_hints ? rig.hints : SkeletonHints{});
  std::string wrong;
  const int right = CoreRolesRight(rig, roles, &wrong);
  Accuracy().right += right;
  Accuracy().total += static_cast<int>(CoreRoles().size());
  EXPECT_EQ(right, static_cast<int>(CoreRoles().size())) << what << ":\n" << wrong;
  EXPECT_TRUE(roles.is_humanoid) << what;
}

// A widely used bone name per role, Mixamo-like, for classes that change other things.
std::string MixamoName(const std::string& role) {
  static const std::map<std::string, std::string> kNames = {
      {"Hips", "Hips"}, {"Spine", "Spine"}, {"Chest", "Spine1"}, {"UpperChest", "Spine2"}, {"Neck", "Neck"},
      {"Head", "Head"}};
  const auto it = kNames.find(role);
  if (it != kNames.end()) return it->second;
  const bool left = role.rfind("Left", 0) == 0;
  const std::string side = left ? "Left" : "Right";
  const std::string part = role.substr(side.size());
  static const std::map<std::string, std::string> kParts = {
      {"Shoulder", "Shoulder"}, {"UpperArm", "Arm"},     {"LowerArm", "ForeArm"}, {"Hand", "Hand"},
      {"MiddleProximal", "HandMiddle1"}, {"UpperLeg", "UpLeg"}, {"LowerLeg", "Leg"}, {"Foot", "Foot"},
      {"Toes", "ToeBase"}};
  return side + kParts.at(part);
}

TEST(MappingWildTest, SkeletonWideAffixesAreCut) {
  const std::vector<std::string> prefixes = {"mixamorig:", "Armature|", "DEF-", "CC_Base_", "Bip01 ",
                                             "Root_",      "Hero_",     "rig|Knight_"};
  for (const std::string& prefix : prefixes) {
    ExpectAllCoreRoles("prefix '" + prefix + "'", Generate([&](const std::string& r) { return prefix + MixamoName(r); }));
  }
  const std::vector<std::string> suffixes = {"_Armature", "_jnt", "_bind", "_Armature_001", ".x"};
  for (const std::string& suffix : suffixes) {
    ExpectAllCoreRoles("suffix '" + suffix + "'", Generate([&](const std::string& r) { return MixamoName(r) + suffix; }));
  }
}

TEST(MappingWildTest, AffixDetectionKeepsSidesAndAnatomy) {
  // ".L"/".R" and "Left" are sides, "Spine" is anatomy: none is an affix to cut.
  EXPECT_EQ(DetectCommonAffixes({"Hand.L", "Foot.L", "Arm.L", "Leg.R"}).suffix, "");
  EXPECT_EQ(DetectCommonAffixes({"LeftHand", "LeftFoot", "LeftArm", "Hips"}).prefix, "");
  EXPECT_EQ(DetectCommonAffixes({"Spine", "Spine1", "Spine2", "Hips"}).prefix, "");
  const NameAffixes a = DetectCommonAffixes({"Hips_jnt", "Spine_jnt", "Head_jnt", "Armature"});
  EXPECT_EQ(a.suffix, "_jnt");
  EXPECT_EQ(AnalyseBoneName("LeftUpLeg_jnt", a).kind, BoneKind::kUpperLeg);
  EXPECT_EQ(AnalyseBoneName("LeftUpLeg_jnt", a).affix_stripped, "_jnt");
}

TEST(MappingWildTest, NamesThatSayNothingFallBackToTopology) {
  // Blender's default names, with and without a shared suffix: the hierarchy and the
  // rest pose alone must give every core role.
  int counter = 0;
  std::map<std::string, std::string> names;
  for (const TemplateJoint& j : HumanoidTemplate()) {
    names[j.role] = counter == 0 ? "Bone" : fmt::format("Bone.{:03d}", counter);
    ++counter;
  }
  ExpectAllCoreRoles("Bone.NNN", Generate([&](const std::string& r) { return names[r]; }));
  ExpectAllCoreRoles("Bone.NNN_Armature", Generate([&](const std::string& r) { return names[r] + "_Armature"; }));
}

TEST(MappingWildTest, JointNamedBonesStartTheBoneBelow) {
  // MMD-style English names: "Left leg" is the hip joint (so the thigh), "Left knee"
  // the shin, "Left ankle" the foot; "Left shoulder" the clavicle above "Left arm".
  const std::map<std::string, std::string> mmd = {
      {"Hips", "Lower body"}, {"Spine", "Upper body"}, {"Chest", "Upper body2"}, {"UpperChest", "Upper body3"},
      {"Neck", "Neck"}, {"Head", "Head"}, {"Shoulder", "shoulder"}, {"UpperArm", "arm"}, {"LowerArm", "elbow"},
      {"Hand", "wrist"}, {"MiddleProximal", "middle1"}, {"UpperLeg", "leg"}, {"LowerLeg", "knee"},
      {"Foot", "ankle"}, {"Toes", "toe"}};
  // Joint words only: "Left hip", "Left shoulder" above "Left elbow" is the upper arm.
  const std::map<std::string, std::string> joints = {
      {"Hips", "pelvis"}, {"Spine", "spine"}, {"Chest", "spine1"}, {"UpperChest", "chest"}, {"Neck", "neck"},
      {"Head", "head"}, {"Shoulder", "clavicle"}, {"UpperArm", "shoulder"}, {"LowerArm", "elbow"},
      {"Hand", "wrist"}, {"MiddleProximal", "middle1"}, {"UpperLeg", "hip"}, {"LowerLeg", "knee"},
      {"Foot", "ankle"}, {"Toes", "toe"}};
  for (const auto* table : {&mmd, &joints}) {
    auto name = [&](const std::string& role) {
      const auto it = table->find(role);
      if (it != table->end()) return it->second;
      const bool left = role.rfind("Left", 0) == 0;
      return std::string(left ? "Left " : "Right ") + table->at(role.substr(left ? 4 : 5));
    };
    ExpectAllCoreRoles(table == &mmd ? "MMD names" : "joint names", Generate(name));
  }
}

TEST(MappingWildTest, ChainOrderMakesALowerLegAboveTheUpperLegImpossible) {
  // Names that contradict the chain order ("LeftLeg" above "LeftUpLeg"): whatever is
  // chosen, the upper leg is above the lower leg on each side.
  GeneratedRig rig = Generate([](const std::string& r) {
    if (r == "LeftUpperLeg") return std::string("LeftLeg");
    if (r == "LeftLowerLeg") return std::string("LeftUpLeg");
    return MixamoName(r);
  });
  const SkeletonRoles roles = AnalyseSkeleton(rig.skeleton);
  const int upper = roles.Find("LeftUpperLeg"), lower = roles.Find("LeftLowerLeg");
  if (upper >= 0 && lower >= 0) {
    bool upper_above = false;
    for (int j = rig.skeleton.parents[lower]; j != kNoParent; j = rig.skeleton.parents[j]) upper_above |= j == upper;
    EXPECT_TRUE(upper_above) << rig.skeleton.names[upper] << " / " << rig.skeleton.names[lower];
  }
  EXPECT_TRUE(upper >= 0 || lower >= 0);
}

TEST(MappingWildTest, ControlNodesLoseAgainstSkinnedBones) {
  // A non-skin MASTER above the hips, a "root_ctrl" above it, a "HEAD" control node
  // beside the body (shallower than the real head), IK foot targets and knee poles.
  const std::vector<ExtraNode> extras = {
      {"root_ctrl", "", {0, 0, 0}, false, ""},
      {"MASTER", "root_ctrl", {0, 0, 0}, false, "Hips"},
      {"HEAD", "root_ctrl", {0, 1.8, 0.3}, false, ""},
      {"IK_foot.L", "MASTER", {0.1, 0.08, 0}, false, ""},
      {"IK_foot.R", "MASTER", {-0.1, 0.08, 0}, false, ""},
      {"knee_pole.L", "MASTER", {0.1, 0.5, 0.5}, false, ""},
      {"hand_target.R", "MASTER", {-0.7, 1.45, 0.2}, false, ""},
  };
  GeneratedRig rig = Generate(
      [](const std::string& r) {
        std::string n = MixamoName(r);
        for (char& c : n) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
        return n;  // "head", "leftfoot": the real bones in lower case
      },
      extras);
  ExpectAllCoreRoles("controls with skin membership", rig);
  ExpectAllCoreRoles("controls, names only", rig, /*use_hints=*/false);
  // The same controls as skin joints (Blender exports every bone): names decide.
  for (size_t i = 0; i < rig.hints.is_skin_joint.size(); ++i) rig.hints.is_skin_joint[i] = true;
  ExpectAllCoreRoles("controls as skin joints", rig);
}

TEST(MappingWildTest, ShortSidedNamesReadAsSides) {
  const std::map<std::string, std::string> words = {
      {"Hips", "hips"}, {"Spine", "spine"}, {"Chest", "spine1"}, {"UpperChest", "chest"}, {"Neck", "neck"},
      {"Head", "head"}, {"Shoulder", "clavicle"}, {"UpperArm", "upperarm"}, {"LowerArm", "forearm"},
      {"Hand", "hand"}, {"MiddleProximal", "middle1"}, {"UpperLeg", "thigh"}, {"LowerLeg", "calf"},
      {"Foot", "foot"}, {"Toes", "toe"}};
  const std::map<std::string, std::string> joint_words = {
      {"Hips", "hips"}, {"Spine", "spine"}, {"Chest", "spine1"}, {"UpperChest", "chest"}, {"Neck", "neck"},
      {"Head", "head"}, {"Shoulder", "collar"}, {"UpperArm", "shoulder"}, {"LowerArm", "elbow"},
      {"Hand", "wrist"}, {"MiddleProximal", "middle1"}, {"UpperLeg", "hip"}, {"LowerLeg", "knee"},
      {"Foot", "ankle"}, {"Toes", "toe"}};
  struct Style {
    const char* what;
    std::function<std::string(bool left, const std::string& word)> name;
  };
  const std::vector<Style> styles = {
      {"lhip", [](bool l, const std::string& w) { return (l ? "l" : "r") + w; }},
      {"l_hand", [](bool l, const std::string& w) { return (l ? "l_" : "r_") + w; }},
      {"hand_l", [](bool l, const std::string& w) { return w + (l ? "_l" : "_r"); }},
      {"L_Hand", [](bool l, const std::string& w) { return (l ? "L_" : "R_") + w; }},
      {"hand_L", [](bool l, const std::string& w) { return w + (l ? "_L" : "_R"); }},
      {"hand.L", [](bool l, const std::string& w) { return w + (l ? ".L" : ".R"); }},
      {"LeftHand", [](bool l, const std::string& w) {
         return (l ? "Left" : "Right") + std::string(1, static_cast<char>(std::toupper(w[0]))) + w.substr(1);
       }},
      {"lefthand", [](bool l, const std::string& w) { return (l ? "left" : "right") + w; }},
  };
  for (const auto* table : {&words, &joint_words}) {
    for (const Style& style : styles) {
      auto name = [&](const std::string& role) {
        const auto it = table->find(role);
        if (it != table->end()) return it->second;
        const bool left = role.rfind("Left", 0) == 0;
        return style.name(left, table->at(role.substr(left ? 4 : 5)));
      };
      ExpectAllCoreRoles(fmt::format("{} ({})", style.what, table == &words ? "bone words" : "joint words"),
                         Generate(name));
    }
  }
}

TEST(MappingWildTest, SidesThatContradictTheGeometryWarn) {
  // Left names on the character's right: the names are kept and a warning says so.
  GeneratedRig rig = Generate([](const std::string& r) {
    std::string n = MixamoName(r);
    if (n.rfind("Left", 0) == 0) return "Right" + n.substr(4);
    if (n.rfind("Right", 0) == 0) return "Left" + n.substr(5);
    return n;
  });
  const SkeletonRoles roles = AnalyseSkeleton(rig.skeleton);
  EXPECT_EQ(roles.Find("LeftUpperLeg"), rig.joint_of_role.at("RightUpperLeg"));
  bool warned = false;
  for (const std::string& w : roles.warnings) warned |= w.find("other side") != std::string::npos;
  EXPECT_TRUE(warned);
}

// The CMU source's neck: "Neck" at "Spine1" (zero length), "Neck1" halfway up.
TEST(MappingWildTest, CmuNeck1DrivesASingleNeckWhereItSits) {
  Skeleton cmu;
  auto add = [&](const char* name, int parent, Vec3 offset) {
    Transform t;
    t.translation = offset;
    return cmu.Add(name, parent, t);
  };
  const int hips = add("Hips", kNoParent, {0, 1.0, 0});
  const int back = add("LowerBack", hips, {0, 0, 0});
  const int spine = add("Spine", back, {0, 0.2, 0});
  const int spine1 = add("Spine1", spine, {0, 0.2, 0});
  const int neck = add("Neck", spine1, {0, 0, 0});
  const int neck1 = add("Neck1", neck, {0, 0.09, 0});
  add("Head", neck1, {0, 0.09, 0});
  for (int s = 0; s < 2; ++s) {
    const double x = s == 0 ? 1 : -1;
    const std::string side = s == 0 ? "Left" : "Right";
    const int sh = add((side + "Shoulder").c_str(), spine1, {0, 0, 0});
    const int arm = add((side + "Arm").c_str(), sh, {0.15 * x, 0.0, 0});
    const int fore = add((side + "ForeArm").c_str(), arm, {0.27 * x, 0, 0});
    const int hand = add((side + "Hand").c_str(), fore, {0.25 * x, 0, 0});
    const int base = add((side + "FingerBase").c_str(), hand, {0, 0, 0});
    add((std::string(s == 0 ? "L" : "R") + "Fingers").c_str(), base, {0.07 * x, 0, 0});
    const int hj = add((std::string(s == 0 ? "L" : "R") + "HipJoint").c_str(), hips, {0, 0, 0});
    const int up = add((side + "UpLeg").c_str(), hj, {0.1 * x, -0.05, 0});
    const int leg = add((side + "Leg").c_str(), up, {0, -0.43, 0});
    const int foot = add((side + "Foot").c_str(), leg, {0, -0.44, 0});
    add((side + "ToeBase").c_str(), foot, {0, -0.06, 0.13});
  }
  // Target: the template, whose one neck joint sits halfway between chest and head.
  GeneratedRig target = Generate(MixamoName);
  Mapping m;
  ASSERT_TRUE(MapSkeletons(cmu, target.skeleton, MapOptions{}, &m));
  std::map<std::string, std::string> source_of;
  for (const BonePair& p : m.pairs) source_of[target.skeleton.names[p.target]] = cmu.names[p.source];
  EXPECT_EQ(source_of["Neck"], "Neck1");
  EXPECT_EQ(source_of["LeftHandMiddle1"], "LFingers");
  EXPECT_EQ(source_of["RightHandMiddle1"], "RFingers");
  for (const BonePair& p : m.pairs) {
    if (target.skeleton.names[p.target] == "Neck") {
      EXPECT_FALSE(p.geometry.empty()) << p.reason;
    }
  }
  // CMU onto itself keeps both neck joints paired one to one.
  Mapping self;
  ASSERT_TRUE(MapSkeletons(cmu, cmu, MapOptions{}, &self));
  for (const BonePair& p : self.pairs) {
    if (p.source == neck || p.source == neck1) {
      EXPECT_EQ(p.source, p.target) << cmu.names[p.source];
    }
  }
}

// glTF JSON for a generated rig: every joint a node with its local translation, one
// skin over the skin joints (no inverseBindMatrices: the rest is the node pose), and
// `extensions` as given.
std::string GltfJson(const GeneratedRig& rig, const std::string& extensions) {
  std::string nodes, joints, roots;
  for (int j = 0; j < rig.skeleton.size(); ++j) {
    std::string children;
    for (int c : rig.skeleton.Children(j)) children += (children.empty() ? "" : ",") + std::to_string(c);
    const Vec3& t = rig.skeleton.rest_local[j].translation;
    nodes += fmt::format("{}{{\"name\":\"{}\",\"translation\":[{},{},{}]{}}}", j ? "," : "", rig.skeleton.names[j],
                         t.x(), t.y(), t.z(), children.empty() ? "" : ",\"children\":[" + children + "]");
    if (rig.hints.is_skin_joint[j]) joints += (joints.empty() ? "" : ",") + std::to_string(j);
    if (rig.skeleton.parents[j] == kNoParent) roots += (roots.empty() ? "" : ",") + std::to_string(j);
  }
  return fmt::format(
      "{{\"asset\":{{\"version\":\"2.0\"}},\"scene\":0,\"scenes\":[{{\"nodes\":[{}]}}],\"nodes\":[{}],"
      "\"skins\":[{{\"joints\":[{}]}}],\"extensionsUsed\":[],\"extensions\":{{{}}}}}",
      roots, nodes, joints, extensions);
}

// The same JSON as a binary glTF (a VRM file is such a GLB): header, one JSON chunk
// padded with spaces to four bytes, no BIN chunk.
std::string GlbOf(std::string json) {
  while (json.size() % 4 != 0) json += ' ';
  auto u32 = [](uint32_t v) {
    std::string b(4, '\0');
    for (int i = 0; i < 4; ++i) b[i] = static_cast<char>((v >> (8 * i)) & 0xff);
    return b;
  };
  const uint32_t total = 12 + 8 + static_cast<uint32_t>(json.size());
  return "glTF" + u32(2) + u32(total) + u32(static_cast<uint32_t>(json.size())) + "JSON" + json;
}

std::string LowerFirst(std::string s) {
  s[0] = static_cast<char>(std::tolower(static_cast<unsigned char>(s[0])));
  return s;
}

// VRM humanBones for the template's core roles (and chest/upperChest), by node index.
std::string VrmExtension(const GeneratedRig& rig, bool vrm1) {
  std::string bones;
  for (const TemplateJoint& t : HumanoidTemplate()) {
    if (t.role.find("Middle") != std::string::npos) continue;
    const std::string label = LowerFirst(t.role);
    const int node = rig.joint_of_role.at(t.role);
    if (vrm1) bones += fmt::format("{}\"{}\":{{\"node\":{}}}", bones.empty() ? "" : ",", label, node);
    else bones += fmt::format("{}{{\"bone\":\"{}\",\"node\":{}}}", bones.empty() ? "" : ",", label, node);
  }
  return vrm1 ? "\"VRMC_vrm\":{\"specVersion\":\"1.0\",\"humanoid\":{\"humanBones\":{" + bones + "}}}"
              : "\"VRM\":{\"humanoid\":{\"humanBones\":[" + bones + "]}}";
}

void ExpectLabelledRigMapsByLabels(const std::string& what_base, const GeneratedRig& rig, bool vrm1) {
  TempDir dir;
  for (const char* file : {"avatar.gltf", "avatar.glb"}) {
    const std::string what = what_base + " (" + file + ")";
    const std::string path = dir.File(file);
    const std::string json = GltfJson(rig, VrmExtension(rig, vrm1));
    WriteFile(path, std::string(file).find(".glb") != std::string::npos ? GlbOf(json) : json);
    Rig loaded;
    const Status st = LoadRig(path, RigLoadOptions{RestSource::kNode, -1}, &loaded);
    ASSERT_TRUE(st) << what << ": " << st.message();
    ASSERT_EQ(loaded.humanoid_label.size(), static_cast<size_t>(loaded.skeleton.size())) << what;
    EXPECT_EQ(loaded.humanoid_label_source, vrm1 ? "VRM 1.0" : "VRM 0.x");
    const SkeletonHints hints = HintsFromRig(loaded);
    const SkeletonRoles roles = AnalyseSkeleton(loaded.skeleton, hints);
    for (const std::string& role : CoreRoles()) {
      const int want = loaded.skeleton.Find(rig.skeleton.names[rig.joint_of_role.at(role)]);
      ++Accuracy().total;
      Accuracy().right += roles.Find(role) == want && want >= 0 ? 1 : 0;
      EXPECT_EQ(roles.Find(role), want) << what << ": " << role;
      if (want >= 0) {
        EXPECT_EQ(roles.reason[want], (vrm1 ? "VRM 1.0 label " : "VRM 0.x label ") + LowerFirst(role)) << what;
      }
    }
  }
}

TEST(MappingWildTest, VrmLabelsAreGroundTruth) {
  // Names that say nothing ("J_Node_07"): the labels alone must give every role.
  int counter = 0;
  std::map<std::string, std::string> names;
  for (const TemplateJoint& j : HumanoidTemplate()) names[j.role] = fmt::format("J_Node_{:02d}", counter++);
  const GeneratedRig opaque = Generate([&](const std::string& r) { return names[r]; });
  ExpectLabelledRigMapsByLabels("VRM 0.x, opaque names", opaque, false);
  ExpectLabelledRigMapsByLabels("VRM 1.0, opaque names", opaque, true);
  // Labels that contradict the names (left and right, thigh and shin swapped).
  const GeneratedRig liar = Generate([](const std::string& r) {
    std::string n = MixamoName(r);
    if (n == "LeftUpLeg") return std::string("RightLeg");
    if (n == "RightLeg") return std::string("LeftUpLeg");
    if (n.rfind("Left", 0) == 0 && n.find("Arm") != std::string::npos) return "Right" + n.substr(4);
    if (n.rfind("Right", 0) == 0 && n.find("Arm") != std::string::npos) return "Left" + n.substr(5);
    return n;
  });
  ExpectLabelledRigMapsByLabels("VRM 0.x, names contradict labels", liar, false);
  ExpectLabelledRigMapsByLabels("VRM 1.0, names contradict labels", liar, true);
}

TEST(MappingWildTest, VrmThumbLabelsFollowTheVersion) {
  EXPECT_EQ(RoleOfVrmLabel("leftThumbProximal", "VRM 0.x"), "LeftThumbMetacarpal");
  EXPECT_EQ(RoleOfVrmLabel("leftThumbIntermediate", "VRM 0.x"), "LeftThumbProximal");
  EXPECT_EQ(RoleOfVrmLabel("leftThumbProximal", "VRM 1.0"), "LeftThumbProximal");
  EXPECT_EQ(RoleOfVrmLabel("upperChest", "VRM 1.0"), "UpperChest");
  EXPECT_EQ(RoleOfVrmLabel("tail", "VRM 1.0"), "");
}

TEST(MappingWildTest, MalformedVrmLabelsWarnAndLoad) {
  const GeneratedRig rig = Generate(MixamoName);
  TempDir dir;
  const std::string path = dir.File("bad.gltf");
  WriteFile(path, GltfJson(rig, "\"VRM\":{\"humanoid\":{\"humanBones\":[{\"bone\":\"hips\",\"node\":999},"
                                "{\"bone\":3},{\"bone\":\"spine\",\"node\":1}]}}"));
  Rig loaded;
  const Status st = LoadRig(path, RigLoadOptions{RestSource::kNode, -1}, &loaded);
  ASSERT_TRUE(st) << st.message();
  int warnings = 0;
  for (const std::string& w : loaded.warnings) warnings += w.find("humanBones") != std::string::npos ||
                                                                   w.find("node 999") != std::string::npos;
  EXPECT_EQ(warnings, 2);
  ASSERT_FALSE(loaded.humanoid_label.empty());
  EXPECT_EQ(loaded.humanoid_label[loaded.skeleton.Find("Spine")], "spine");
}

}  // namespace
}  // namespace bvhfit
