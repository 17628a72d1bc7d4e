// Torque's node names (src/torque_names.h), worked out by hand from the rules of
// Torque3D's loader (AssimpAppNode: empty -> "null"; TSShapeLoader::recurseSubshape and
// getUniqueName: depth-first, case-insensitive duplicates get B, C, ..., bounds skipped)
// and of assimp (glTF: "nodes[i]" for an unnamed node, a made-up "ROOT" above several
// scene roots; BVH: "EndSite_<joint>").
#include <string>
#include <vector>

#include <gtest/gtest.h>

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

}  // namespace
}  // namespace bvhfit
