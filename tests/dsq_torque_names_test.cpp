// Torque's node names (src/torque_names.h), worked out by hand from the rules of
// Torque3D's loader (AssimpAppNode: empty -> "null"; TSShapeLoader::recurseSubshape and
// getUniqueName: depth-first, case-insensitive duplicates get B, C, ..., bounds skipped)
// and of assimp (glTF: "nodes[i]" for an unnamed node, a made-up "ROOT" above several
// scene roots; BVH: "EndSite_<joint>").
#include <cctype>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "src/torque_names.h"
#include "tests/test_util.h"

namespace bvhfit {
namespace {

std::vector<std::string> Names(const TorqueShape& shape) {
  std::vector<std::string> out;
  for (const TorqueShapeNode& n : shape.nodes) out.push_back(n.name);
  return out;
}

std::vector<int> Parents(const TorqueShape& shape) {
  std::vector<int> out;
  for (const TorqueShapeNode& n : shape.nodes) out.push_back(n.parent);
  return out;
}

TEST(TorqueNames, SuffixesCountInBase16WithLettersFromA) {
  // getUniqueName writes the counter least significant digit first, digits 'A'..'P'.
  EXPECT_EQ(TorqueUniqueSuffix(0), "");
  EXPECT_EQ(TorqueUniqueSuffix(1), "B");
  EXPECT_EQ(TorqueUniqueSuffix(2), "C");
  EXPECT_EQ(TorqueUniqueSuffix(15), "P");
  EXPECT_EQ(TorqueUniqueSuffix(16), "AB");   // 16 = 0x10: 'A' + 0, then 'A' + 1
  EXPECT_EQ(TorqueUniqueSuffix(17), "BB");   // 0x11
  EXPECT_EQ(TorqueUniqueSuffix(32), "AC");   // 0x20
  EXPECT_EQ(TorqueUniqueSuffix(256), "AAB");  // 0x100
}

TEST(TorqueNames, DuplicatesEmptyNamesAndBoundsByHand) {
  // assimp's tree, depth-first. RobotExpressive's pattern: a mesh node "Torso" before
  // the bone "torso" of the same name (any case).
  const std::vector<AssimpNode> tree = {
      {"Scene", kNoParent, -1},  // 0
      {"Torso", 0, -1},          // 1 the mesh node: first, keeps its name
      {"Armature", 0, -1},       // 2
      {"torso", 2, 0},           // 3 the bone: "torso" is taken (case-insensitive) -> "torsoB"
      {"TORSO", 3, -1},          // 4 "TORSO", "TORSOB" taken -> "TORSOC"
      {"", 3, -1},               // 5 empty -> "null"
      {"", 3, -1},               // 6 -> "nullB"
      {"TorsoB", 2, 1},          // 7 a real "TorsoB" after the made-up one: "TorsoB" taken -> "TorsoBB"
      {"bounds", 0, -1},         // 8 not a shape node, and neither is anything under it
      {"Hand", 8, 2},            // 9
      {"Null", 0, -1},           // 10 "Null", "NullB" taken -> "NullC"
  };
  const TorqueShape shape = TorqueShapeFromAssimp(tree, 3);
  EXPECT_EQ(Names(shape), (std::vector<std::string>{"Scene", "Torso", "Armature", "torsoB", "TORSOC", "null", "nullB",
                                                    "TorsoBB", "NullC"}));
  EXPECT_EQ(Parents(shape), (std::vector<int>{kNoParent, 0, 0, 2, 3, 3, 3, 2, 0}));
  EXPECT_EQ(shape.node_of_rig, (std::vector<int>{3, 7, -1}));
  EXPECT_EQ(shape.nodes[5].assimp_name, "");
  EXPECT_EQ(shape.nodes[3].assimp_name, "torso");
}

TEST(TorqueNames, BvhJointsAndEndSites) {
  Skeleton s;
  const int hips = s.Add("Hips", kNoParent, Transform{});
  const int spine = s.Add("Spine", hips, Transform{});
  const int leg = s.Add("Leg", hips, Transform{});
  const int foot = s.Add("Leg", leg, Transform{});  // a duplicate joint name
  s.end_sites.assign(s.size(), {});
  s.end_sites[spine] = {Vec3(0, 1, 0)};
  s.end_sites[foot] = {Vec3(0, -1, 0)};
  const TorqueShape shape = TorqueShapeFromAssimp(AssimpNodesOfBvh(s), s.size());
  EXPECT_EQ(Names(shape),
            (std::vector<std::string>{"Hips", "Spine", "EndSite_Spine", "Leg", "LegB", "EndSite_Leg"}));
  EXPECT_EQ(Parents(shape), (std::vector<int>{kNoParent, 0, 1, 0, 3, 4}));
  EXPECT_EQ(shape.node_of_rig, (std::vector<int>{0, 1, 3, 4}));
}

// A glTF whose nodes have no names, with `scene_roots` as the scene's nodes.
std::string SmallGltf(const std::string& scene_roots) {
  return R"({"asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": )" + scene_roots +
         R"(}], "nodes": [{"children": [1]}, {"name": "Hips", "children": [3]}, {}, {"name": ""}]})";
}

TEST(TorqueNames, UnnamedGltfNodesAndAMadeUpRoot) {
  testing::TempDir dir;
  Rig rig;
  rig.format = "gltf";
  rig.skeleton.Add("joint_0", kNoParent, Transform{});
  rig.skeleton.Add("Hips", 0, Transform{});
  rig.skeleton.Add("joint_3", 1, Transform{});
  rig.gltf_node = {0, 1, 3};

  // Two scene roots: assimp puts "ROOT" above them; unnamed nodes are "nodes[i]".
  rig.path = dir.File("two_roots.gltf");
  testing::WriteFile(rig.path, SmallGltf("[0, 2]"));
  TorqueShape shape;
  ASSERT_TRUE(TorqueShapeOfRig(rig, &shape).ok());
  EXPECT_EQ(Names(shape), (std::vector<std::string>{"ROOT", "nodes[0]", "Hips", "nodes[3]", "nodes[2]"}));
  EXPECT_EQ(Parents(shape), (std::vector<int>{kNoParent, 0, 1, 2, 0}));
  EXPECT_EQ(shape.node_of_rig, (std::vector<int>{1, 2, 3}));

  // One scene root: it is the tree's root itself; node 2 is outside the scene.
  rig.path = dir.File("one_root.gltf");
  testing::WriteFile(rig.path, SmallGltf("[0]"));
  ASSERT_TRUE(TorqueShapeOfRig(rig, &shape).ok());
  EXPECT_EQ(Names(shape), (std::vector<std::string>{"nodes[0]", "Hips", "nodes[3]"}));
  EXPECT_EQ(shape.node_of_rig, (std::vector<int>{0, 1, 2}));
}

// Step 1 against assimp itself: the node tree `assimp info` prints (the system's assimp
// CLI, when installed) has the names and the order src/torque_names.cpp hands Torque.
TEST(TorqueNames, AssimpNamesAndOrderMatchTheAssimpCommandLineTool) {
  int code = -1;
  testing::RunShell("command -v assimp", &code);
  if (code != 0) GTEST_SKIP() << "the assimp command-line tool is not installed";
  const char* const files[] = {
      "gltf/khronos_cesium/CesiumMan_embedded.gltf", "gltf/quaternius_cc0/RobotExpressive_robot.glb",
      "gltf/raylib_cc0/girl.glb",  "gltf/quaternius_cc0/Wizard.glb", "gltf/fox_bevy/Fox.glb",
      "gltf/synthetic_skins/simple_skin_assimp.gltf", "bvh/bandai_namco/dataset-1_walk_normal_002.bvh",
      "bvh/assimp_cmu/01_01.bvh"};
  for (const char* relative : files) {
    const std::string path = testing::SharedDataset(relative);
    if (!testing::FileExists(path)) GTEST_SKIP() << "no shared datasets";
    SCOPED_TRACE(relative);
    const std::string out = testing::RunShell("assimp info '" + path + "' 2>/dev/null", &code);
    ASSERT_EQ(code, 0);
    const size_t start = out.find("Node hierarchy:");
    ASSERT_NE(start, std::string::npos);
    std::vector<std::string> from_assimp;
    std::istringstream lines(out.substr(start + std::string("Node hierarchy:").size()));
    std::string line;
    std::getline(lines, line);  // the rest of the heading line
    const std::regex tree_prefix("^[ \\t]*((\xe2\x94\x82|\xe2\x94\x9c|\xe2\x94\x94|\xe2\x95\xb4|\xe2\x94\x80)[ ]*)*");
    const std::regex meshes_suffix(" \\((mesh|meshes) [0-9, ]+\\)$");
    while (std::getline(lines, line) && !line.empty()) {
      from_assimp.push_back(std::regex_replace(std::regex_replace(line, tree_prefix, ""), meshes_suffix, ""));
    }
    Rig rig;
    ASSERT_TRUE(LoadRig(path, RigLoadOptions{}, &rig).ok());
    TorqueShape shape;
    ASSERT_TRUE(TorqueShapeOfRig(rig, &shape).ok());
    std::vector<std::string> ours;
    for (const TorqueShapeNode& n : shape.nodes) ours.push_back(n.assimp_name);
    EXPECT_EQ(ours, from_assimp);
  }
}

TEST(TorqueNames, InfoPrintsTheNamesATorqueShapeGivesTheRig) {
  const std::string robot = testing::SharedDataset("gltf/quaternius_cc0/RobotExpressive_robot.glb");
  if (!testing::FileExists(robot)) GTEST_SKIP() << "no shared datasets";
  const auto r = testing::RunCli({"info", "--torque-names", "--json", robot});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json j = nlohmann::json::parse(r.out);
  const nlohmann::json& nodes = j.at("torque_nodes");
  // A rig node keeps its name unless a node before it in the shape has it in any case:
  // RobotExpressive's mesh nodes Torso, Head, Shoulder.L, ... come before their bones.
  int renamed = 0;
  for (const nlohmann::json& rig_node : j.at("rig_nodes")) {
    const std::string name = rig_node.at("name");
    const int t = rig_node.at("torque_index");
    bool earlier = false;
    for (int i = 0; i < t; ++i) {
      std::string other = nodes[i].at("assimp_name");
      std::string a = other, b = name;
      for (char& c : a) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
      for (char& c : b) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
      earlier = earlier || a == b;
    }
    EXPECT_EQ(rig_node.at("torque_name"), earlier ? name + "B" : name);
    EXPECT_EQ(nodes[t].at("rig_index"), rig_node.at("rig_index"));
    renamed += earlier ? 1 : 0;
  }
  EXPECT_EQ(renamed, 8);  // the issue's count of tracks that went to mesh nodes
  // The text form names the shape size and shows each rename with assimp's name.
  const auto text = testing::RunCli({"info", "--torque-names", robot});
  ASSERT_EQ(text.exit_code, 0) << text.err;
  EXPECT_NE(text.out.find("58 nodes, 44 of them the rig's 44 nodes"), std::string::npos) << text.out;
  EXPECT_NE(text.out.find("TorsoB (assimp: 'Torso') rig "), std::string::npos) << text.out;
  // Bad input: exit 2 with the file named.
  const auto bad = testing::RunCli({"info", "--torque-names", "/nonexistent/robot.glb"});
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_NE(bad.err.find("/nonexistent/robot.glb"), std::string::npos);
}

}  // namespace
}  // namespace bvhfit
