// The node list of the shape Torque builds when it loads a rig file itself, and the names
// it gives those nodes. A DSQ sequence finds its nodes in a shape by name (TSShape::
// importSequences: TSShape::findName, case-insensitive), so a DSQ must use exactly these
// names; a name the shape does not have is dropped without a message by Torque3D and
// fails the whole import in TGE/TSE ("sequence node ... not found in base shape").
//
// How a file becomes Torque's node list (Torque3D's bundled assimp loader):
//
// 1. assimp makes a node tree (aiNode).
//    glTF (glTF2Importer ImportNodes/ImportNode): the scene's root nodes (the `scene`
//    property, else scene 0); one root node becomes the tree's root itself, several (or
//    none) get a made-up parent named "ROOT". Children keep the file's `children` order.
//    A node's name is its `name`, or, when that is empty, its id "nodes[i]" (i = the
//    glTF node index; assimp's LazyDict id, "nodes_i" in assimp before 5.1). assimp does
//    not make names unique.
//    BVH (BVHLoader ReadNode/ReadEndSite): one node per joint named by the joint's name
//    token, and one per End Site named "EndSite_<joint>", a child of its joint, in the
//    order the file lists them (our skeleton keeps End Sites apart from child joints; an
//    End Site is put after the joint's child joints, which is the file's order whenever
//    only leaves have End Sites, as in every BVH we know).
// 2. Torque (AssimpAppNode's constructor) renames an empty name "null".
// 3. TSShapeLoader::recurseSubshape adds the nodes depth-first from the root (a node
//    before its children, children in order), skipping any node named "bounds" (any case)
//    with its subtree, and names each one getUniqueName(name): the name itself when no
//    node added before it has that name case-insensitively, else the name plus the first
//    free suffix of "B", "C", ... "P", "AB", "BB", ... (the counter i = 1, 2, ... written
//    in base 16 with digits 'A'..'P', least significant first). So the first "Torso" stays
//    "Torso" and a later bone "torso" becomes "torsoB".
//
// A .dts target is already a Torque shape: its nodes, in the file's order and names, are the
// shape's (src/rig_dts.h).
//
// Not modelled: the user's TSShapeConstructor neverImport patterns (empty by default) and
// a root node that is itself named "bounds" or "Sequence*" (Torque then loads no shape).
#pragma once

#include <string>
#include <vector>

#include "src/rig.h"
#include "src/status.h"

namespace bvhfit {

// One node as assimp hands it to Torque: the name assimp gave it and its parent, in the
// depth-first order of assimp's tree (parent < index; kNoParent for the root).
struct AssimpNode {
  std::string name;
  int parent = kNoParent;
  int rig_node = -1;  // the Rig skeleton index of this node; -1 when the rig does not hold it
};

// One node of Torque's shape.
struct TorqueShapeNode {
  std::string name;         // Torque's name, unique case-insensitively
  std::string assimp_name;  // the name before Torque's rules (step 1 above)
  int parent = kNoParent;   // index into TorqueShape::nodes
  int rig_node = -1;        // the Rig skeleton index; -1 when the rig does not hold it
};

struct TorqueShape {
  std::vector<TorqueShapeNode> nodes;  // Torque's node order
  std::vector<int> node_of_rig;        // per Rig skeleton index: its index in `nodes`, -1 when Torque has none
};

// assimp's name for glTF node `gltf_index`: its name, or "nodes[<index>]" when it is empty.
std::string AssimpGltfNodeName(const std::string& name, int gltf_index);

// getUniqueName's suffix for counter i: "" for 0, "B" for 1, ..., "P" for 15, "AB" for 16.
std::string TorqueUniqueSuffix(int i);

// Steps 2 and 3 on assimp's tree: Torque's shape nodes (bounds subtrees left out).
TorqueShape TorqueShapeFromAssimp(const std::vector<AssimpNode>& assimp_nodes, int num_rig_nodes);

// assimp's tree for a BVH skeleton (joints and their End Sites), rig_node = joint index.
std::vector<AssimpNode> AssimpNodesOfBvh(const Skeleton& skeleton);

// The whole chain for a loaded rig. glTF rigs read `rig.path` again (every node of the
// scene, meshes and all, is a node of Torque's shape, not only the rig's joints).
Status TorqueShapeOfRig(const Rig& rig, TorqueShape* out);

// The local transform (parent_from_node, the rig's units and orthonormal frames) that
// Torque's shape holds for each rig node when no sequence moves it: the node TRS in the
// file (glTF: the nodes' TRS even when the rig's rest came from the bind pose; BVH: the
// OFFSETs). A DSQ leaves out a track only where the motion equals it in every frame.
Status TorqueDefaultLocal(const Rig& rig, std::vector<Transform>* default_local);

}  // namespace bvhfit
