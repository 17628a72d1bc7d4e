// Property tests: generated variants of the real rigs must keep the hand-written roles
// of tests/mapping_tables.h. A variant (fixed seeds, many trials) gets
// - names translated into another convention (Mixamo, Unreal, VRM, 3ds Max, Second
//   Life, Daz Genesis, Rigify DEF-, Quaternius, Torque, CMU, Daz/Poser, Biovision,
//   Bandai); the other joints get neutral names ("Bone.017") unless they are
//   helpers/accessories/fingers/eyes (no convention here renames those), which keep theirs;
// - zero-length helper nodes with neutral names inserted between random parents and
//   children (and above the root), and accessory leaves (sockets, IK targets);
// - a random child order (the depth-first array is rebuilt).
// Then (a) every table joint's image has the table role, (b) mapping the original onto
// the variant (and back) pairs every table joint with its image, and (c) no inserted
// node gets a role or a pair.
#include <functional>
#include <map>
#include <random>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <gtest/gtest.h>

#include "heuristics/bone_names.h"
#include "heuristics/mapping.h"
#include "src/rig.h"
#include "tests/mapping_tables.h"
#include "tests/test_util.h"

namespace bvhfit {
namespace {

using mapping_tables::Resolve;
using mapping_tables::Table;

struct Convention {
  std::string name;
  // Hips, Spine, Chest, UpperChest, Neck, Head.
  std::map<std::string, std::string> trunk;
  // Shoulder, UpperArm, LowerArm, Hand, UpperLeg, LowerLeg, Foot, Toes -> base name.
  std::map<std::string, std::string> limb;
  std::function<std::string(const std::string& base, bool left)> sided;
};

std::map<std::string, std::string> Limbs(const char* shoulder, const char* upper_arm, const char* lower_arm,
                                         const char* hand, const char* upper_leg, const char* lower_leg,
                                         const char* foot, const char* toes) {
  return {{"Shoulder", shoulder}, {"UpperArm", upper_arm}, {"LowerArm", lower_arm}, {"Hand", hand},
          {"UpperLeg", upper_leg}, {"LowerLeg", lower_leg}, {"Foot", foot}, {"Toes", toes}};
}
std::map<std::string, std::string> Trunk(const char* hips, const char* spine, const char* chest,
                                         const char* upper_chest, const char* neck, const char* head) {
  return {{"Hips", hips}, {"Spine", spine}, {"Chest", chest}, {"UpperChest", upper_chest}, {"Neck", neck},
          {"Head", head}};
}

// Bone lists as the conventions publish them (Mixamo, UE4/5 Mannequin, VRM 0.x, 3ds Max
// Biped, Second Life, Daz Genesis 8, Rigify deform bones, ...).
std::vector<Convention> Conventions() {
  return {
      {"mixamo", Trunk("mixamorig:Hips", "mixamorig:Spine", "mixamorig:Spine1", "mixamorig:Spine2", "mixamorig:Neck",
                       "mixamorig:Head"),
       Limbs("Shoulder", "Arm", "ForeArm", "Hand", "UpLeg", "Leg", "Foot", "ToeBase"),
       [](const std::string& b, bool l) { return std::string("mixamorig:") + (l ? "Left" : "Right") + b; }},
      {"unreal", Trunk("pelvis", "spine_01", "spine_02", "spine_03", "neck_01", "head"),
       Limbs("clavicle", "upperarm", "lowerarm", "hand", "thigh", "calf", "foot", "ball"),
       [](const std::string& b, bool l) { return b + (l ? "_l" : "_r"); }},
      {"vrm", Trunk("J_Bip_C_Hips", "J_Bip_C_Spine", "J_Bip_C_Chest", "J_Bip_C_UpperChest", "J_Bip_C_Neck",
                    "J_Bip_C_Head"),
       Limbs("Shoulder", "UpperArm", "LowerArm", "Hand", "UpperLeg", "LowerLeg", "Foot", "ToeBase"),
       [](const std::string& b, bool l) { return std::string(l ? "J_Bip_L_" : "J_Bip_R_") + b; }},
      {"3dsmax", Trunk("Bip01 Pelvis", "Bip01 Spine", "Bip01 Spine1", "Bip01 Spine2", "Bip01 Neck", "Bip01 Head"),
       Limbs("Clavicle", "UpperArm", "Forearm", "Hand", "Thigh", "Calf", "Foot", "Toe0"),
       [](const std::string& b, bool l) { return std::string(l ? "Bip01 L " : "Bip01 R ") + b; }},
      {"secondlife", Trunk("mPelvis", "mTorso", "mChest", "mSpine4", "mNeck", "mHead"),
       Limbs("Collar", "Shoulder", "Elbow", "Wrist", "Hip", "Knee", "Ankle", "Toe"),
       [](const std::string& b, bool l) { return "m" + b + (l ? "Left" : "Right"); }},
      {"genesis", Trunk("hip", "abdomenLower", "chestLower", "chestUpper", "neckLower", "head"),
       Limbs("Collar", "ShldrBend", "ForearmBend", "Hand", "ThighBend", "Shin", "Foot", "Toe"),
       [](const std::string& b, bool l) { return (l ? "l" : "r") + b; }},
      {"rigify", Trunk("DEF-hips", "DEF-spine", "DEF-chest", "DEF-upper_chest", "DEF-neck", "DEF-head"),
       Limbs("shoulder", "upper_arm", "forearm", "hand", "thigh", "shin", "foot", "toe"),
       [](const std::string& b, bool l) { return "DEF-" + b + (l ? ".L" : ".R"); }},
      {"quaternius", Trunk("Hips", "Abdomen", "Torso", "UpperTorso", "Neck", "Head"),
       Limbs("Shoulder", "UpperArm", "LowerArm", "Palm", "UpperLeg", "LowerLeg", "Foot", "Toes"),
       [](const std::string& b, bool l) { return b + (l ? ".L" : ".R"); }},
      {"torque", Trunk("Pelvis", "Spine", "Spine1", "Spine2", "Neck", "Head"),
       Limbs("Clavicle", "UpperArm", "ForeArm", "Hand", "Thigh", "Calf", "Foot", "Toe"),
       [](const std::string& b, bool l) { return (l ? "L" : "R") + b; }},
      {"cmu_mb", Trunk("Hips", "Spine", "Spine1", "Spine2", "Neck", "Head"),
       Limbs("Shoulder", "Arm", "ForeArm", "Hand", "UpLeg", "Leg", "Foot", "ToeBase"),
       [](const std::string& b, bool l) { return (l ? "Left" : "Right") + b; }},
      {"daz_poser", Trunk("hip", "abdomen", "chest", "chest2", "neck", "head"),
       Limbs("Collar", "Shldr", "ForeArm", "Hand", "Thigh", "Shin", "Foot", "Toe"),
       [](const std::string& b, bool l) { return (l ? "l" : "r") + b; }},
      {"biovision", Trunk("Hips", "Spine", "Chest", "Chest2", "Neck", "Head"),
       Limbs("Collar", "Shoulder", "Elbow", "Wrist", "Hip", "Knee", "Ankle", "Toes"),
       [](const std::string& b, bool l) { return (l ? "Left" : "Right") + b; }},
      {"bandai", Trunk("Hips", "Spine", "Chest", "UpperChest", "Neck", "Head"),
       Limbs("Shoulder", "UpperArm", "LowerArm", "Hand", "UpperLeg", "LowerLeg", "Foot", "Toes"),
       [](const std::string& b, bool l) { return b + (l ? "_L" : "_R"); }},
  };
}

// The name a convention gives a table role ("" when it has none).
std::string ConventionName(const Convention& c, const Table& t, const std::string& role) {
  if (role == "Junction") return c.trunk.at(t.spine_joints >= 2 ? "UpperChest" : "Chest");
  if (c.trunk.count(role)) return c.trunk.at(role);
  for (const char* side : {"Left", "Right"}) {
    if (role.rfind(side, 0) != 0) continue;
    const std::string base = role.substr(std::string(side).size());
    if (c.limb.count(base)) return c.sided(c.limb.at(base), std::string(side) == "Left");
  }
  return "";
}

bool KeepName(const std::string& name) {
  const BoneKind k = AnalyseBoneName(name).kind;
  return k == BoneKind::kHelper || k == BoneKind::kAccessory || k == BoneKind::kNonHumanoid ||
         k == BoneKind::kContainer || k == BoneKind::kRoot || k == BoneKind::kFinger || k == BoneKind::kEye ||
         k == BoneKind::kJaw;
}

struct Variant {
  Skeleton skeleton;
  std::vector<int> image;     // base joint -> variant joint
  std::vector<bool> inserted; // per variant joint
  std::string description;
};

struct Node {
  std::string name;
  int parent;
  Transform rest;
  std::vector<Vec3> end_sites;
  int origin;  // base joint, or -1 when inserted
};

Variant MakeVariant(const Rig& rig, const Table& table, const Convention* convention, bool strip_names,
                    std::mt19937* rng) {
  const Skeleton& base = rig.skeleton;
  std::vector<Node> nodes;
  for (int j = 0; j < base.size(); ++j) {
    nodes.push_back({base.names[j], base.parents[j], base.rest_local[j],
                     j < static_cast<int>(base.end_sites.size()) ? base.end_sites[j] : std::vector<Vec3>{}, j});
  }
  std::string description;
  // Names.
  if (convention != nullptr || strip_names) {
    std::vector<std::string> role_of(base.size());
    for (const auto& [role, name] : table.roles) role_of[Resolve(rig, name)] = role;
    for (int j = 0; j < base.size(); ++j) {
      std::string fresh;
      if (!role_of[j].empty() && !strip_names) {
        // Roles the convention has no name for (Root, eyes, fingers) keep their name.
        fresh = role_of[j] == "Root" ? base.names[j] : ConventionName(*convention, table, role_of[j]);
        if (fresh.empty()) fresh = base.names[j];
      }
      if (fresh.empty() && (strip_names || !KeepName(base.names[j]))) fresh = fmt::format("Bone.{:03d}", j);
      if (!fresh.empty()) nodes[j].name = fresh;
    }
    description += strip_names ? " names stripped" : " names as " + convention->name;
  }
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  const std::vector<std::string> helper_names = {"Bone.{:03d}", "grp_offset{}", "locator{}", "jnt_extra{}"};
  // Zero-length helpers between random parents and children (or above a root).
  const int helpers = static_cast<int>(unit(*rng) * 5);
  for (int h = 0; h < helpers; ++h) {
    const int child = static_cast<int>(unit(*rng) * nodes.size()) % static_cast<int>(nodes.size());
    Node helper{fmt::format(fmt::runtime(helper_names[h % helper_names.size()]), 900 + h), nodes[child].parent,
                Transform::Identity(), {}, -1};
    nodes.push_back(helper);
    nodes[child].parent = static_cast<int>(nodes.size()) - 1;
    description += " +helper above " + nodes[child].name;
  }
  // Accessory leaves with a real offset.
  const std::vector<std::string> accessory_names = {"socket_prop{}", "IK_target{}", "Weapon{}", "PoleTarget{}"};
  const int accessories = static_cast<int>(unit(*rng) * 3);
  for (int a = 0; a < accessories; ++a) {
    const int parent = static_cast<int>(unit(*rng) * nodes.size()) % static_cast<int>(nodes.size());
    Transform offset;
    offset.translation = Vec3(unit(*rng) - 0.5, unit(*rng) - 0.5, unit(*rng) - 0.5) * 0.3;
    nodes.push_back({fmt::format(fmt::runtime(accessory_names[a % accessory_names.size()]), a), parent, offset, {}, -1});
    description += " +accessory under " + nodes[parent].name;
  }
  // Depth-first rebuild with shuffled children.
  std::vector<std::vector<int>> children(nodes.size());
  std::vector<int> roots;
  for (size_t i = 0; i < nodes.size(); ++i) {
    if (nodes[i].parent < 0) roots.push_back(static_cast<int>(i));
    else children[nodes[i].parent].push_back(static_cast<int>(i));
  }
  const bool shuffle = unit(*rng) < 0.7;
  if (shuffle) {
    description += " shuffled";
    std::shuffle(roots.begin(), roots.end(), *rng);
    for (auto& c : children) std::shuffle(c.begin(), c.end(), *rng);
  }
  Variant v;
  v.image.assign(base.size(), -1);
  std::function<void(int, int)> emit = [&](int node, int parent) {
    const int index = v.skeleton.Add(nodes[node].name, parent, nodes[node].rest);
    v.skeleton.end_sites[index] = nodes[node].end_sites;
    v.inserted.push_back(nodes[node].origin < 0);
    if (nodes[node].origin >= 0) v.image[nodes[node].origin] = index;
    for (int c : children[node]) emit(c, index);
  };
  for (int r : roots) emit(r, kNoParent);
  v.description = description;
  return v;
}

struct Base {
  std::string file;
  RestSource rest;
  bool strip_ok;  // positional (unnamed) mapping recovers the table
};

TEST(MappingPropertyTest, VariantsKeepTheHandWrittenRoles) {
  const std::vector<Table> tables = mapping_tables::Tables();
  const std::vector<Convention> conventions = Conventions();
  const std::vector<Base> bases = {
      {"bvh/assimp_cmu/01_01.bvh", RestSource::kBind, false},
      {"bvh/makehuman_cmu/02_02_cmu_daz.bvh", RestSource::kBind, false},
      {"bvh/makehuman_cmu/10_01_cmu_biovision_style.bvh", RestSource::kBind, false},
      {"bvh/assimp_boxing/Boxing_Toes.bvh", RestSource::kBind, false},
      {"bvh/bandai_namco/dataset-1_walk_normal_002.bvh", RestSource::kBind, false},
      {"bvh/makehuman_rigs/tpose_default163.bvh", RestSource::kBind, false},
      {"bvh/makehuman_rigs/walk1_mhx_dummy.bvh", RestSource::kBind, false},
      {"gltf/quaternius_cc0/RobotExpressive_robot.glb", RestSource::kBind, false},
      {"gltf/quaternius_cc0/Wizard.glb", RestSource::kNode, false},
      {"gltf/raylib_cc0/girl.glb", RestSource::kBind, false},
      {"gltf/khronos_cesium/RiggedFigure.glb", RestSource::kBind, true},
      {"gltf/khronos_cesium/CesiumMan_embedded.gltf", RestSource::kBind, true},
      {"gltf/raylib_cc0/greenman.glb", RestSource::kBind, false},
  };
  constexpr int kTrialsPerBase = 16;
  int trials = 0;
  for (size_t b = 0; b < bases.size(); ++b) {
    const Table* table = nullptr;
    for (const Table& t : tables) {
      for (const std::string& f : t.files) {
        if (f == bases[b].file) table = &t;
      }
    }
    ASSERT_NE(table, nullptr) << bases[b].file;
    Rig rig;
    RigLoadOptions options;
    options.rest = bases[b].rest;
    ASSERT_TRUE(LoadRig(testing::SharedDataset(bases[b].file), options, &rig).ok());
    std::mt19937 rng(1234 + static_cast<unsigned>(b));
    for (int trial = 0; trial < kTrialsPerBase; ++trial) {
      const int pick = static_cast<int>(rng() % (conventions.size() + 2));
      const bool strip = pick == static_cast<int>(conventions.size()) && bases[b].strip_ok;
      const Convention* convention = pick < static_cast<int>(conventions.size()) ? &conventions[pick] : nullptr;
      const Variant v = MakeVariant(rig, *table, convention, strip, &rng);
      const std::string what = fmt::format("{} trial {}:{}", bases[b].file, trial, v.description);
      ++trials;
      // (a) roles of the variant.
      const SkeletonRoles roles = AnalyseSkeleton(v.skeleton);
      for (const auto& [role, name] : table->roles) {
        const int j = v.image[Resolve(rig, name)];
        const std::string want =
            role == "Junction" ? (table->spine_joints >= 2 ? "UpperChest" : "Chest") : role;
        EXPECT_EQ(roles.role[j], want) << what << ": " << name << " renamed " << v.skeleton.names[j] << " ("
                                       << roles.reason[j] << ")";
      }
      for (int j = 0; j < v.skeleton.size(); ++j) {
        if (v.inserted[j]) {
          EXPECT_EQ(roles.role[j], "") << what << ": inserted " << v.skeleton.names[j];
        }
      }
      // (b) original <-> variant, both ways.
      for (int direction = 0; direction < 2; ++direction) {
        Mapping m;
        const Skeleton& s = direction == 0 ? rig.skeleton : v.skeleton;
        const Skeleton& t = direction == 0 ? v.skeleton : rig.skeleton;
        ASSERT_TRUE(MapSkeletons(s, t, MapOptions{}, &m).ok());
        std::map<int, int> by_source;
        for (const BonePair& p : m.pairs) by_source[p.source] = p.target;
        for (const auto& [role, name] : table->roles) {
          const int original = Resolve(rig, name);
          const int src = direction == 0 ? original : v.image[original];
          const int dst = direction == 0 ? v.image[original] : original;
          auto it = by_source.find(src);
          ASSERT_NE(it, by_source.end()) << what << ": " << role << " unmapped (direction " << direction << ")";
          EXPECT_EQ(it->second, dst) << what << ": " << role << " (direction " << direction << ")";
        }
        for (const BonePair& p : m.pairs) {
          const int variant_joint = direction == 0 ? p.target : p.source;
          EXPECT_FALSE(v.inserted[variant_joint]) << what << ": inserted node mapped";
        }
      }
    }
  }
  EXPECT_EQ(trials, static_cast<int>(bases.size()) * kTrialsPerBase);
}

}  // namespace
}  // namespace bvhfit
