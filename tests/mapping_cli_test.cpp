// `bvhfit map SOURCE TARGET [--json] [--map OVERRIDE.txt] [--rest bind|node]` end to end.
#include <set>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "tests/test_util.h"

namespace bvhfit {
namespace {

using ::bvhfit::testing::RunCli;
using ::bvhfit::testing::SharedDataset;
using ::bvhfit::testing::SourcePath;
using ::bvhfit::testing::TempDir;
using ::bvhfit::testing::WriteFile;

const std::string kExample = "bvh/biovision_classic/example1.bvh";
const std::string kGirl = "gltf/raylib_cc0/girl.glb";

TEST(MappingCliTest, TablePrintsPairsThenUnmappedNodes) {
  const auto r = RunCli({"map", SharedDataset(kExample), SharedDataset(kGirl)});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("LeftUpLeg"), std::string::npos);
  EXPECT_NE(r.out.find("UpperLeg.L"), std::string::npos);
  EXPECT_NE(r.out.find("LeftUpperLeg"), std::string::npos);
  const size_t src = r.out.find("unmapped source");
  const size_t tgt = r.out.find("unmapped target");
  ASSERT_NE(src, std::string::npos);
  ASSERT_NE(tgt, std::string::npos);
  EXPECT_LT(src, tgt);
  // girl's IK helpers are listed as unmapped target nodes.
  EXPECT_NE(r.out.find("IKLegPole.L", tgt), std::string::npos);
}

TEST(MappingCliTest, JsonHasExactlyTheDocumentedShape) {
  const auto r = RunCli({"map", SharedDataset(kExample), SharedDataset(kGirl), "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json j = nlohmann::json::parse(r.out);
  std::set<std::string> keys;
  for (auto it = j.begin(); it != j.end(); ++it) keys.insert(it.key());
  EXPECT_EQ(keys, (std::set<std::string>{"pairs", "unmapped_source", "unmapped_target", "warnings"}));
  bool found = false;
  for (const auto& p : j["pairs"]) {
    std::set<std::string> pk;
    for (auto it = p.begin(); it != p.end(); ++it) pk.insert(it.key());
    // The original keys keep their meaning; "evidence" is added.
    EXPECT_EQ(pk, (std::set<std::string>{"source", "source_name", "target", "target_name", "role", "confidence",
                                         "reason", "evidence"}));
    if (p["source_name"] == "LeftUpLeg") {
      // example1.bvh: LeftUpLeg is joint 12 (Hips, Chest, Neck, Head, 4 left arm,
      // 4 right arm joints come first); girl.glb: UpperLeg.L.
      EXPECT_EQ(p["source"], 12);
      EXPECT_EQ(p["target_name"], "UpperLeg.L");
      EXPECT_EQ(p["role"], "LeftUpperLeg");
      EXPECT_GT(p["confidence"].get<double>(), 0.5);
      found = true;
    }
  }
  EXPECT_TRUE(found);
  for (const auto& u : j["unmapped_target"]) {
    EXPECT_TRUE(u.contains("index"));
    EXPECT_TRUE(u.contains("name"));
  }
  // Source and target counts add up: every joint is paired or listed unmapped once.
  EXPECT_EQ(j["pairs"].size() + j["unmapped_source"].size(), 18u);  // example1 has 18 joints
}

TEST(MappingCliTest, OverrideFileWinsAndBadOneFailsWithTheLine) {
  testing::TempDir dir;
  const std::string good = dir.File("ov.txt");
  testing::WriteFile(good, "# swap on purpose\nLeftUpLeg = UpperLeg.R\n");
  auto r = RunCli({"map", SharedDataset(kExample), SharedDataset(kGirl), "--json", "--map", good});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json j = nlohmann::json::parse(r.out);
  for (const auto& p : j["pairs"]) {
    if (p["source_name"] == "LeftUpLeg") {
      EXPECT_EQ(p["target_name"], "UpperLeg.R");
    }
    if (p["target_name"] == "UpperLeg.L") ADD_FAILURE() << "the guess for UpperLeg.L survived the override";
  }
  const std::string bad = dir.File("bad.txt");
  testing::WriteFile(bad, "Hips = Root\nLeftUpLeg UpperLeg.L\n");
  r = RunCli({"map", SharedDataset(kExample), SharedDataset(kGirl), "--map", bad});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_EQ(r.out, "");
  EXPECT_NE(r.err.find("bad.txt:2"), std::string::npos) << r.err;
  const std::string unknown = dir.File("unknown.txt");
  testing::WriteFile(unknown, "Hips = Root\n\nLeftUpLeg = NoSuchNode\n");
  r = RunCli({"map", SharedDataset(kExample), SharedDataset(kGirl), "--map", unknown});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_EQ(r.out, "");
  EXPECT_NE(r.err.find("unknown.txt:3"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("NoSuchNode"), std::string::npos) << r.err;
}

TEST(MappingCliTest, FoxIsReportedNotHumanoid) {
  const auto r = RunCli({"map", SharedDataset(kExample), SharedDataset("gltf/fox_bevy/Fox.glb"), "--json"});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("not humanoid"), std::string::npos) << r.err;
  const nlohmann::json j = nlohmann::json::parse(r.out);
  bool warned = false;
  for (const auto& w : j["warnings"]) warned |= w.get<std::string>().find("not humanoid") != std::string::npos;
  EXPECT_TRUE(warned);
  for (const auto& p : j["pairs"]) EXPECT_LE(p["confidence"].get<double>(), 0.3);
}

TEST(MappingCliTest, RestOptionAndBadInputs) {
  auto r = RunCli({"map", SharedDataset(kExample), SharedDataset("gltf/quaternius_cc0/Wizard.glb"), "--rest", "node"});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  r = RunCli({"map", SharedDataset(kExample), SharedDataset(kGirl), "--rest", "sideways"});
  EXPECT_EQ(r.exit_code, 2);
  r = RunCli({"map", SharedDataset(kExample), "/nonexistent/rig.glb"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_EQ(r.out, "");
  r = RunCli({"map", SharedDataset(kExample)});
  EXPECT_EQ(r.exit_code, 2);
}

// A sparse rig (7 joints, the legs one leaf bone each): `map` finds the hips at
// "root", and `retarget` must measure the same body for its up axis and scale.
TEST(MappingCliTest, SparseRigMapAndRetargetAgreeOnThePelvis) {
  TempDir dir;
  const std::string rig = dir.File("sparse.bvh");
  WriteFile(rig,
            "HIERARCHY\nROOT root\n{\n OFFSET 0 100 0\n CHANNELS 6 Xposition Yposition Zposition Zrotation "
            "Xrotation Yrotation\n"
            " JOINT LeftLeg\n {\n  OFFSET 10 -5 0\n  CHANNELS 3 Zrotation Xrotation Yrotation\n"
            "  End Site\n  {\n   OFFSET 0 -90 5\n  }\n }\n"
            " JOINT RightLeg\n {\n  OFFSET -10 -5 0\n  CHANNELS 3 Zrotation Xrotation Yrotation\n"
            "  End Site\n  {\n   OFFSET 0 -90 5\n  }\n }\n"
            " JOINT spine\n {\n  OFFSET 0 30 0\n  CHANNELS 3 Zrotation Xrotation Yrotation\n"
            "  JOINT head\n  {\n   OFFSET 0 30 0\n   CHANNELS 3 Zrotation Xrotation Yrotation\n"
            "   End Site\n   {\n    OFFSET 0 15 0\n   }\n  }\n"
            "  JOINT LeftArm\n  {\n   OFFSET 15 25 0\n   CHANNELS 3 Zrotation Xrotation Yrotation\n"
            "   End Site\n   {\n    OFFSET 50 0 0\n   }\n  }\n"
            "  JOINT RightArm\n  {\n   OFFSET -15 25 0\n   CHANNELS 3 Zrotation Xrotation Yrotation\n"
            "   End Site\n   {\n    OFFSET -50 0 0\n   }\n  }\n }\n}\n"
            "MOTION\nFrames: 1\nFrame Time: 0.033333\n0 100 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0\n");
  const std::string walk = SourcePath("datasets/walk_cmu31.bvh");
  const auto map = RunCli({"map", walk, rig, "--json"});
  ASSERT_EQ(map.exit_code, 0) << map.err;
  const nlohmann::json j = nlohmann::json::parse(map.out);
  std::string hips;
  for (const auto& p : j["pairs"]) {
    if (p["role"] == "Hips") hips = p["target_name"];
  }
  EXPECT_EQ(hips, "root");
  const auto retarget = RunCli({"retarget", walk, rig, "-o", dir.File("out.bvh")});
  ASSERT_EQ(retarget.exit_code, 0) << retarget.err;
  const std::string all = retarget.out + retarget.err;
  EXPECT_EQ(all.find("no pelvis"), std::string::npos) << all;
  EXPECT_NE(all.find("upper body of 'root'"), std::string::npos) << all;
}

// A VRM-labelled glTF: the pair says which label decided it and what the skin says.
TEST(MappingCliTest, JsonEvidenceNamesTheLabelAndTheSkin) {
  TempDir dir;
  const std::string rig = dir.File("labelled.gltf");
  // Hips (0) with two one-bone legs and a spine (3) carrying head and arms; the
  // labels name opaque nodes.
  WriteFile(rig, R"({"asset":{"version":"2.0"},"scene":0,"scenes":[{"nodes":[0]}],
    "nodes":[{"name":"n0","translation":[0,1,0],"children":[1,2,3]},
             {"name":"n1","translation":[0.1,-0.05,0]},{"name":"n2","translation":[-0.1,-0.05,0]},
             {"name":"n3","translation":[0,0.3,0],"children":[4,5,6]},
             {"name":"n4","translation":[0,0.3,0]},{"name":"n5","translation":[0.15,0.25,0]},
             {"name":"n6","translation":[-0.15,0.25,0]}],
    "skins":[{"joints":[0,1,2,3,4,5,6]}],
    "extensions":{"VRMC_vrm":{"specVersion":"1.0","humanoid":{"humanBones":{
      "hips":{"node":0},"leftUpperLeg":{"node":1},"rightUpperLeg":{"node":2},"chest":{"node":3},
      "head":{"node":4},"leftUpperArm":{"node":5},"rightUpperArm":{"node":6}}}}}})");
  const auto r = RunCli({"map", SourcePath("datasets/walk_cmu31.bvh"), rig, "--json", "--rest", "node"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json j = nlohmann::json::parse(r.out);
  bool found = false;
  for (const auto& p : j["pairs"]) {
    if (p["target_name"] != "n1") continue;
    found = true;
    EXPECT_EQ(p["role"], "LeftUpperLeg");
    EXPECT_EQ(p["evidence"]["target"]["label"], "leftUpperLeg");
    EXPECT_EQ(p["evidence"]["target"]["skin"], "joint");
    EXPECT_EQ(p["evidence"]["source"]["skin"], "unknown");
    EXPECT_NE(p["reason"].get<std::string>().find("VRM 1.0 label leftUpperLeg"), std::string::npos) << p["reason"];
  }
  EXPECT_TRUE(found) << r.out;
}

}  // namespace
}  // namespace bvhfit
