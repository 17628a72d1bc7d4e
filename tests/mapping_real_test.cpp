// Mapping on the real rigs in ../shared/datasets, against tables written by hand.
//
// Each table below was written from the joint names and hierarchies of the files
// (dumped with `grep JOINT` for BVH and the glTF JSON node tree), not from the
// mapper's output. Conventions used in the tables (the design decisions of
// heuristics/mapping.h):
// - "Hips" is where both legs and the spine meet (lowest common ancestor), so it is
//   MakeHuman's "root", MHX's "Root", girl's "Root", Quaternius' "Body".
// - "Junction" is the arm junction (the chest joint where both arms and the neck
//   attach); its profile role is UpperChest when two or more spine joints lie below it,
//   else Chest. "Spine" is the first spine joint above the hips that is not at the
//   hips' position (CMU "LowerBack" coincides with "Hips" and is skipped).
// - The spine joints between hips and junction are paired by relative height, so the
//   tests require Spine<->Spine only when both files have exactly one spine joint.
// - A role missing from a table means the rig has no such joint (RobotExpressive has
//   no hand joint: its palms and thumb hang off LowerArm; MakeHuman has toe digits but
//   no single toe bone; Biovision files end the leg at the ankle).
#include <algorithm>
#include <map>
#include <set>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "heuristics/mapping.h"
#include "src/rig.h"
#include "tests/mapping_tables.h"
#include "tests/test_util.h"

namespace bvhfit {
namespace {

using ::bvhfit::testing::SharedDataset;
using mapping_tables::Resolve;
using mapping_tables::Table;
using mapping_tables::Tables;

struct Loaded {
  std::string label;  // table name + file + rest
  const Table* table;
  Rig rig;
};

const std::vector<Table>& AllTables() {
  static const std::vector<Table> tables = Tables();
  return tables;
}

// Every file of every table, glTF files in both rest poses.
const std::vector<Loaded>& AllRigs() {
  static const std::vector<Loaded> rigs = [] {
    std::vector<Loaded> out;
    for (const Table& t : AllTables()) {
      for (const std::string& f : t.files) {
        const bool gltf = f.find("gltf/") == 0;
        for (RestSource rest : {RestSource::kBind, RestSource::kNode}) {
          if (!gltf && rest == RestSource::kNode) continue;
          Loaded l;
          l.table = &t;
          l.label = t.name + " (" + f + (gltf ? (rest == RestSource::kBind ? ", bind)" : ", node)") : ")");
          RigLoadOptions options;
          options.rest = rest;
          Status s = LoadRig(SharedDataset(f), options, &l.rig);
          EXPECT_TRUE(s.ok()) << s.message();
          if (s.ok()) out.push_back(std::move(l));
        }
      }
    }
    return out;
  }();
  return rigs;
}

TEST(MappingRealTest, TablesResolveToJoints) {
  // Guards the tables themselves: every name must exist in its file.
  for (const Loaded& l : AllRigs()) {
    for (const auto& [role, name] : l.table->roles) {
      EXPECT_GE(Resolve(l.rig, name), 0) << l.label << ": table names missing joint " << name;
      if (role != "Junction") {
        EXPECT_GE(HumanoidRoleIndex(role), 0) << role;
      }
    }
  }
}

TEST(MappingRealTest, EachRigGetsItsHandWrittenRoles) {
  for (const Loaded& l : AllRigs()) {
    const SkeletonRoles roles = AnalyseSkeleton(l.rig.skeleton);
    EXPECT_TRUE(roles.is_humanoid) << l.label;
    for (const auto& [role, name] : l.table->roles) {
      const int j = Resolve(l.rig, name);
      if (j < 0) continue;
      if (role == "Junction") {
        const std::string want = l.table->spine_joints >= 2 ? "UpperChest" : "Chest";
        EXPECT_EQ(roles.role[j], want) << l.label << ": " << name;
      } else {
        EXPECT_EQ(roles.role[j], role) << l.label << ": " << name << " (" << roles.reason[j] << ")";
      }
    }
    for (const std::string& name : l.table->never) {
      const int j = Resolve(l.rig, name);
      ASSERT_GE(j, 0) << l.label << ": " << name;
      EXPECT_EQ(roles.role[j], "") << l.label << ": helper " << name << " got a role";
    }
  }
}

// The cross product: every rig against every rig (both directions).
TEST(MappingRealTest, EveryPairMapsSharedRolesAndNothingElse) {
  const std::vector<Loaded>& rigs = AllRigs();
  int checked_pairs = 0, chain_pairs = 0;
  for (const Loaded& a : rigs) {
    for (const Loaded& b : rigs) {
      Mapping m;
      ASSERT_TRUE(MapSkeletons(a.rig.skeleton, b.rig.skeleton, MapOptions{}, &m).ok());
      const std::string what = a.label + " -> " + b.label;
      EXPECT_TRUE(m.source_is_humanoid && m.target_is_humanoid) << what;
      std::map<int, int> by_source;
      for (const BonePair& p : m.pairs) by_source[p.source] = p.target;
      // Shared roles are paired.
      for (const auto& [role, a_name] : a.table->roles) {
        auto it = b.table->roles.find(role);
        if (it == b.table->roles.end()) continue;
        if (role == "Spine" && (a.table->spine_joints != 1 || b.table->spine_joints != 1)) continue;
        if (role == "Neck" && (a.table->neck_joints != 1 || b.table->neck_joints != 1)) continue;
        const int s = Resolve(a.rig, a_name), t = Resolve(b.rig, it->second);
        ASSERT_GE(s, 0);
        ASSERT_GE(t, 0);
        auto found = by_source.find(s);
        ASSERT_NE(found, by_source.end()) << what << ": " << role << " " << a_name << " unmapped";
        EXPECT_EQ(found->second, t) << what << ": " << role << " " << a_name << " -> "
                                    << b.rig.skeleton.names[found->second] << ", expected " << it->second;
        ++checked_pairs;
      }
      // No pair crosses roles of the tables; helpers stay out.
      std::map<int, std::string> a_role, b_role;
      for (const auto& [role, name] : a.table->roles) a_role[Resolve(a.rig, name)] = role;
      for (const auto& [role, name] : b.table->roles) b_role[Resolve(b.rig, name)] = role;
      std::set<int> a_never, b_never;
      for (const std::string& n : a.table->never) a_never.insert(Resolve(a.rig, n));
      for (const std::string& n : b.table->never) b_never.insert(Resolve(b.rig, n));
      std::map<int, int> target_of;
      std::set<int> paired_targets;
      for (const BonePair& p : m.pairs) target_of[p.source] = p.target, paired_targets.insert(p.target);
      auto paired_ancestor = [](const Skeleton& sk, auto is_paired, int j) {
        for (int a = sk.parents[j]; a != kNoParent; a = sk.parents[a]) {
          if (is_paired(a)) return a;
        }
        return -1;
      };
      for (const BonePair& p : m.pairs) {
        const bool chain = p.role.empty();
        if (chain) {
          // A chain joint (CMU's LowerBack) pairs only with a joint between the same two
          // pairs: its nearest paired ancestors are a pair. It has no limb role in the
          // tables; a spine joint may be one (spine joints pair by height, and a rig
          // with more of them has some the other side has no role for).
          ++chain_pairs;  // over all rig pairs
          EXPECT_EQ(p.reason.rfind("topology: joint ", 0), 0u) << what << ": " << p.reason;
          auto limb_role = [](const std::map<int, std::string>& roles, int j) {
            auto it = roles.find(j);
            return it != roles.end() && it->second != "Spine" ? it->second : std::string();
          };
          EXPECT_EQ(limb_role(a_role, p.source), "") << what << ": chain pair " << a.rig.skeleton.names[p.source];
          EXPECT_EQ(limb_role(b_role, p.target), "") << what << ": chain pair " << b.rig.skeleton.names[p.target];
          const int sa = paired_ancestor(a.rig.skeleton, [&](int j) { return target_of.count(j) > 0; }, p.source);
          const int ta = paired_ancestor(b.rig.skeleton, [&](int j) { return paired_targets.count(j) > 0; }, p.target);
          ASSERT_GE(sa, 0) << what;
          EXPECT_EQ(target_of[sa], ta) << what << ": chain pair " << a.rig.skeleton.names[p.source] << " -> "
                                       << b.rig.skeleton.names[p.target] << " under different pairs";
          EXPECT_LE(p.confidence, kChainConfidence);
        } else {
          EXPECT_EQ(a_never.count(p.source), 0u) << what << ": helper " << a.rig.skeleton.names[p.source] << " mapped";
          EXPECT_EQ(b_never.count(p.target), 0u) << what << ": helper " << b.rig.skeleton.names[p.target] << " mapped";
        }
        auto ra = a_role.find(p.source);
        auto rb = b_role.find(p.target);
        if (ra == a_role.end() || rb == b_role.end()) continue;
        const bool torso = (ra->second == "Spine" || ra->second == "Junction") &&
                           (rb->second == "Spine" || rb->second == "Junction");
        if (torso) {
          EXPECT_EQ(ra->second, rb->second) << what << ": spine joint paired with the arm junction";
        } else {
          EXPECT_EQ(ra->second, rb->second) << what << ": " << a.rig.skeleton.names[p.source] << " -> "
                                            << b.rig.skeleton.names[p.target];
        }
      }
      // Every pair has a role from the profile and a confidence in (0, 1].
      for (const BonePair& p : m.pairs) {
        if (!p.role.empty()) {
          EXPECT_GE(HumanoidRoleIndex(p.role), 0) << what << ": " << p.role;
        }
        EXPECT_GT(p.confidence, 0.0);
        EXPECT_LE(p.confidence, 1.0);
      }
      EXPECT_EQ(m.pairs.size() + m.unmapped_source.size(), static_cast<size_t>(a.rig.skeleton.size()));
      EXPECT_EQ(m.pairs.size() + m.unmapped_target.size(), static_cast<size_t>(b.rig.skeleton.size()));
    }
  }
  EXPECT_GT(checked_pairs, 10000);  // the cross product really ran
  EXPECT_GT(chain_pairs, 0);        // and the chain-pair checks were exercised
}

TEST(MappingRealTest, SpinePairsKeepTheirOrderAlongTheSpine) {
  // Where spine counts differ, the in-between joints pair by relative height; they must
  // never cross (a lower joint paired with a higher one) or pair with hips/junction.
  for (const Loaded& a : AllRigs()) {
    for (const Loaded& b : AllRigs()) {
      Mapping m;
      ASSERT_TRUE(MapSkeletons(a.rig.skeleton, b.rig.skeleton, MapOptions{}, &m).ok());
      const SkeletonRoles ra = AnalyseSkeleton(a.rig.skeleton), rb = AnalyseSkeleton(b.rig.skeleton);
      std::vector<std::pair<double, double>> along;
      for (const BonePair& p : m.pairs) {
        if (p.role != "Spine" && p.role != "Chest" && p.role != "UpperChest") continue;
        along.push_back({ra.spine_position[p.source], rb.spine_position[p.target]});
      }
      std::sort(along.begin(), along.end());
      for (size_t i = 1; i < along.size(); ++i) {
        EXPECT_LE(along[i - 1].second, along[i].second) << a.label << " -> " << b.label;
      }
    }
  }
}

TEST(MappingRealTest, CesiumManSidesAgreeWithItsGeometry) {
  // Independent of the mapper: from the rest positions, facing = the toe direction,
  // up = hips -> head, left = up x forward; the joints the mapper calls Left* must lie
  // on that side of the hips/chest (see the table comment for the hand derivation).
  for (RestSource rest : {RestSource::kBind, RestSource::kNode}) {
    Rig rig;
    RigLoadOptions options;
    options.rest = rest;
    ASSERT_TRUE(LoadRig(SharedDataset("gltf/khronos_cesium/CesiumMan_embedded.gltf"), options, &rig).ok());
    const std::vector<Vec3> pos = RestWorldPositions(rig.skeleton);
    auto node = [&](int n) { return pos[Resolve(rig, "#" + std::to_string(n))]; };
    const Vec3 up = (node(20) - node(2)).normalized();
    Vec3 forward = (node(10) - node(9)) + (node(6) - node(5));
    forward = (forward - forward.dot(up) * up).normalized();
    const Vec3 left = up.cross(forward);
    const SkeletonRoles roles = AnalyseSkeleton(rig.skeleton);
    for (const char* role : {"LeftUpperLeg", "LeftFoot", "LeftUpperArm", "LeftHand"}) {
      const int j = roles.Find(role);
      ASSERT_GE(j, 0) << role;
      const Vec3 base = std::string(role).find("Leg") != std::string::npos || std::string(role).find("Foot") != std::string::npos
                            ? node(2)
                            : node(12);
      EXPECT_GT((pos[j] - base).dot(left), 0.0) << role << " is not on the character's left";
    }
    for (const char* role : {"RightUpperLeg", "RightFoot", "RightUpperArm", "RightHand"}) {
      const int j = roles.Find(role);
      ASSERT_GE(j, 0) << role;
      const Vec3 base = std::string(role).find("Arm") != std::string::npos || std::string(role).find("Hand") != std::string::npos
                            ? node(12)
                            : node(2);
      EXPECT_LT((pos[j] - base).dot(left), 0.0) << role << " is not on the character's right";
    }
    ASSERT_TRUE(roles.facing_known);
    EXPECT_GT(roles.left.dot(left), 0.9);
  }
}

TEST(MappingRealTest, FoxIsReportedAsNotHumanoid) {
  Rig fox, cmu;
  ASSERT_TRUE(LoadRig(SharedDataset("gltf/fox_bevy/Fox.glb"), RigLoadOptions{}, &fox).ok());
  ASSERT_TRUE(LoadRig(SharedDataset("bvh/assimp_cmu/01_01.bvh"), RigLoadOptions{}, &cmu).ok());
  const SkeletonRoles roles = AnalyseSkeleton(fox.skeleton);
  EXPECT_FALSE(roles.is_humanoid);
  for (int direction = 0; direction < 2; ++direction) {
    Mapping m;
    const Skeleton& s = direction == 0 ? cmu.skeleton : fox.skeleton;
    const Skeleton& t = direction == 0 ? fox.skeleton : cmu.skeleton;
    ASSERT_TRUE(MapSkeletons(s, t, MapOptions{}, &m).ok());
    EXPECT_EQ(m.source_is_humanoid, direction == 0);
    EXPECT_EQ(m.target_is_humanoid, direction == 1);
    bool warned = false;
    for (const std::string& w : m.warnings) warned |= w.find("not humanoid") != std::string::npos;
    EXPECT_TRUE(warned);
    for (const BonePair& p : m.pairs) {
      EXPECT_LE(p.confidence, kNonHumanoidConfidence);
      EXPECT_NE(p.reason.find("non-humanoid"), std::string::npos);
    }
  }
  // The tail is never a spine or limb.
  for (int j = 0; j < fox.skeleton.size(); ++j) {
    if (fox.skeleton.names[j].find("Tail") != std::string::npos) {
      EXPECT_EQ(roles.role[j], "");
    }
  }
}

TEST(MappingRealTest, BandaiRestPoseIsFlaggedAndSidesComeFromNames) {
  Rig rig;
  ASSERT_TRUE(LoadRig(SharedDataset("bvh/bandai_namco/dataset-1_walk_normal_002.bvh"), RigLoadOptions{}, &rig).ok());
  const SkeletonRoles roles = AnalyseSkeleton(rig.skeleton);
  EXPECT_FALSE(roles.geometry_usable);
  EXPECT_TRUE(roles.is_humanoid);
  bool warned = false;
  for (const std::string& w : roles.warnings) warned |= w.find("not a standing pose") != std::string::npos;
  EXPECT_TRUE(warned);
}

TEST(MappingRealTest, QuaterniusHipsConflictIsReported) {
  Rig rig;
  ASSERT_TRUE(LoadRig(SharedDataset("gltf/quaternius_cc0/RobotExpressive_robot.glb"), RigLoadOptions{}, &rig).ok());
  const SkeletonRoles roles = AnalyseSkeleton(rig.skeleton);
  bool warned = false;
  for (const std::string& w : roles.warnings) {
    warned |= w.find("'Hips' is named like the hips") != std::string::npos && w.find("'Body'") != std::string::npos;
  }
  EXPECT_TRUE(warned);
}

TEST(MappingRealTest, SolverHelperAssignRolesMatchesAnalyse) {
  Rig rig;
  ASSERT_TRUE(LoadRig(SharedDataset("gltf/raylib_cc0/girl.glb"), RigLoadOptions{}, &rig).ok());
  const std::vector<std::string> roles = AssignRoles(rig.skeleton);
  ASSERT_EQ(roles.size(), static_cast<size_t>(rig.skeleton.size()));
  EXPECT_EQ(roles[rig.skeleton.Find("Root")], "Hips");
  EXPECT_EQ(roles[rig.skeleton.Find("Head")], "Head");
  EXPECT_EQ(roles[rig.skeleton.Find("UpperArm.L")], "LeftUpperArm");
}

}  // namespace
}  // namespace bvhfit
