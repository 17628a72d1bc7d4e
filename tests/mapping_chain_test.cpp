// Chain joints: unpaired joints between two paired joints (CMU's LowerBack, LHipJoint,
// Neck1) pair with the other side's joints on the same path. Expected pairs here come
// from the CMU hierarchy read by eye (Hips > LowerBack > Spine, Hips > LHipJoint >
// LeftUpLeg, Neck > Neck1 > Head), not from the mapper.
#include <map>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "heuristics/mapping.h"
#include "src/rig.h"
#include "tests/test_util.h"

namespace bvhfit {
namespace {

Skeleton Cmu() {
  Rig rig;
  EXPECT_TRUE(LoadRig(testing::SharedDataset("bvh/assimp_cmu/01_01.bvh"), RigLoadOptions{}, &rig).ok());
  return rig.skeleton;
}

// Source name -> target name for the chain pairs (role "").
std::map<std::string, std::string> ChainPairs(const Skeleton& s, const Skeleton& t) {
  Mapping m;
  EXPECT_TRUE(MapSkeletons(s, t, MapOptions{}, &m).ok());
  std::map<std::string, std::string> out;
  for (const BonePair& p : m.pairs) {
    if (!p.role.empty()) continue;
    out[s.names[p.source]] = t.names[p.target];
    EXPECT_LE(p.confidence, kChainConfidence) << p.reason;
    EXPECT_GT(p.confidence, 0.0) << p.reason;
  }
  return out;
}

// A copy of `s` with a node inserted above joint `child` at `fraction` of the way from
// the child's parent to the child (0: at the parent, a zero-length helper).
Skeleton InsertAbove(const Skeleton& s, const std::string& child, const std::string& name, double fraction) {
  const int c = s.Find(child);
  Skeleton out;
  std::vector<int> index_of(s.size(), -1);
  for (int j = 0; j < s.size(); ++j) {
    int parent = s.parents[j] == kNoParent ? kNoParent : index_of[s.parents[j]];
    Transform rest = s.rest_local[j];
    if (j == c) {
      Transform helper = Transform::Identity();
      helper.translation = fraction * s.rest_local[j].translation;
      parent = out.Add(name, parent, helper);
      rest.translation = (1.0 - fraction) * s.rest_local[j].translation;
    }
    index_of[j] = out.Add(s.names[j], parent, rest);
    out.end_sites[index_of[j]] = s.end_sites[j];
  }
  return out;
}

TEST(MappingChainTest, CmuOntoItselfPairsEveryChainJoint) {
  const Skeleton cmu = Cmu();
  const std::map<std::string, std::string> want = {
      {"LowerBack", "LowerBack"}, {"LHipJoint", "LHipJoint"}, {"RHipJoint", "RHipJoint"}, {"Neck", "Neck"},
      {"LeftFingerBase", "LeftFingerBase"}, {"RightFingerBase", "RightFingerBase"}};
  EXPECT_EQ(ChainPairs(cmu, cmu), want);
}

TEST(MappingChainTest, ReasonNamesThePathEnds) {
  const Skeleton cmu = Cmu();
  Mapping m;
  ASSERT_TRUE(MapSkeletons(cmu, cmu, MapOptions{}, &m).ok());
  for (const BonePair& p : m.pairs) {
    // CMU's zero-length Neck sits between the arm junction and Neck1, where the neck
    // bone starts (the Neck role).
    if (cmu.names[p.source] == "Neck") {
      EXPECT_EQ(p.reason, "topology: joint 1 of 1 between Spine1 and Neck1 on both sides");
      return;
    }
  }
  ADD_FAILURE() << "Neck not paired";
}

TEST(MappingChainTest, TwistHelperMidwayLeavesTheHipJointPaired) {
  // Target: Hips > LHipJoint > LeftUpLeg_twist (halfway) > LeftUpLeg. LHipJoint sits on
  // the hips (fraction 0) on both sides, the helper at 0.5 has no partner.
  const Skeleton cmu = Cmu();
  const Skeleton target = InsertAbove(cmu, "LeftUpLeg", "LeftUpLeg_twist", 0.5);
  const std::map<std::string, std::string> got = ChainPairs(cmu, target);
  EXPECT_EQ(got.count("LHipJoint"), 1u);
  if (got.count("LHipJoint")) {
    EXPECT_EQ(got.at("LHipJoint"), "LHipJoint");
  }
  for (const auto& [s, t] : got) EXPECT_NE(t, "LeftUpLeg_twist") << s;
  EXPECT_EQ(got.size(), 6u);
}

TEST(MappingChainTest, ZeroLengthHelperBesideAZeroLengthJointIsAmbiguous) {
  // Target: Hips > helper (on the hips) > RHipJoint (on the hips) > RightUpLeg: which of
  // the two stands for the source's RHipJoint cannot be told, so neither pairs.
  const Skeleton cmu = Cmu();
  const Skeleton target = InsertAbove(cmu, "RHipJoint", "grp_offset", 0.0);
  const std::map<std::string, std::string> got = ChainPairs(cmu, target);
  EXPECT_EQ(got.count("RHipJoint"), 0u);
  for (const auto& [s, t] : got) EXPECT_NE(t, "grp_offset") << s;
  EXPECT_EQ(got.count("LHipJoint"), 1u);  // the other side is untouched
}

TEST(MappingChainTest, BranchingJointOnThePathPairsNothingThere) {
  // An accessory leaf under the target's LowerBack makes it a branch point: that path
  // is skipped, the others still pair.
  const Skeleton cmu = Cmu();
  Skeleton target = cmu;
  Transform socket = Transform::Identity();
  socket.translation = Vec3(0, 0, 5);
  target.Add("socket_back", target.Find("LowerBack"), socket);
  const std::map<std::string, std::string> got = ChainPairs(cmu, target);
  EXPECT_EQ(got.count("LowerBack"), 0u);
  EXPECT_EQ(got.count("Neck"), 1u);
  EXPECT_EQ(got.count("LHipJoint"), 1u);
}

}  // namespace
}  // namespace bvhfit
