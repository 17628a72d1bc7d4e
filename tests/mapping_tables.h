// Hand-written expected roles for the real rigs in ../shared/datasets, shared by the
// mapping tests. See tests/mapping_real_test.cpp for how they were written.
#pragma once

#include <map>
#include <string>
#include <utility>
#include <vector>

#include "src/rig.h"

namespace bvhfit::mapping_tables {

struct Table {
  std::string name;                      // short label for messages
  std::vector<std::string> files;        // relative to ../shared/datasets; same skeleton
  int spine_joints = 0;                  // spine joints between hips and junction (with a role or not)
  std::map<std::string, std::string> roles;  // role (or "Junction") -> joint name ("#N" = glTF node N)
  std::vector<std::string> never;        // helpers/accessories: never in any pair
  // Joints between the arm junction and the head that are named like a neck. With
  // more than one, the neck pairs with the one at the most similar place along the
  // chest-to-head path (geometry decides, heuristics/mapping.cpp), not by name.
  int neck_joints = 1;
};

// Adds LeftX/RightX.
inline void Sided(Table* t, const std::string& role, const std::string& left, const std::string& right) {
  t->roles["Left" + role] = left;
  t->roles["Right" + role] = right;
}

// {role, joint name with "*" where the side goes}: most rigs spell both sides with one
// affix pair ("Left*"/"Right*", "*.L"/"*.R"), so a table lists each limb joint once.
using SidedJoints = std::vector<std::pair<std::string, std::string>>;

// Adds LeftRole/RightRole for each of `joints`, "*" replaced by `left` and by `right`.
inline void SidedAll(Table* t, const std::string& left, const std::string& right, const SidedJoints& joints) {
  for (const auto& [role, pattern] : joints) {
    const size_t star = pattern.find('*');
    std::string l = pattern, r = pattern;
    l.replace(star, 1, left);
    r.replace(star, 1, right);
    Sided(t, role, l, r);
  }
}

inline std::vector<Table> Tables() {
  std::vector<Table> out;
  // Biovision's names (Collar = clavicle, Shoulder = upper arm, Hip = thigh), and the
  // limb names of Blender-made rigs (Quaternius, raylib): shared by several tables.
  const SidedJoints biovision = {{"Shoulder", "*Collar"}, {"UpperArm", "*Shoulder"}, {"LowerArm", "*Elbow"},
                                 {"Hand", "*Wrist"},      {"UpperLeg", "*Hip"},      {"LowerLeg", "*Knee"},
                                 {"Foot", "*Ankle"}};
  const SidedJoints blender = {{"Shoulder", "Shoulder.*"}, {"UpperArm", "UpperArm.*"}, {"LowerArm", "LowerArm.*"},
                               {"UpperLeg", "UpperLeg.*"}, {"LowerLeg", "LowerLeg.*"}, {"Foot", "Foot.*"}};
  {
    // CMU MotionBuilder-friendly (cgspeed): zero-length LHipJoint/LowerBack/Neck/
    // LeftShoulder coincide with their parents; LeftShoulder is the clavicle. The neck
    // bone starts at Neck1 (Neck has no length), so Neck1 is the Neck.
    Table t{"cmu_mb", {"bvh/assimp_cmu/01_01.bvh", "bvh/makehuman_cmu/12_03_cmu_mb.bvh"}, 1, {}, {}};
    t.roles = {{"Hips", "Hips"}, {"Spine", "Spine"}, {"Junction", "Spine1"}, {"Neck", "Neck1"}, {"Head", "Head"}};
    SidedAll(&t, "Left", "Right",
             {{"Shoulder", "*Shoulder"}, {"UpperArm", "*Arm"}, {"LowerArm", "*ForeArm"}, {"Hand", "*Hand"},
              {"UpperLeg", "*UpLeg"}, {"LowerLeg", "*Leg"}, {"Foot", "*Foot"}, {"Toes", "*ToeBase"}});
    t.never = {"LHipJoint", "RHipJoint", "LowerBack"};
    out.push_back(t);
  }
  {
    // CMU Daz/Poser-friendly: lCollar = clavicle, lShldr = upper arm, lButtock is a
    // pelvis bone above the thigh. Fingers have two joints.
    Table t{"cmu_daz", {"bvh/makehuman_cmu/02_02_cmu_daz.bvh", "bvh/makehuman_cmu/03_03_cmu_daz_fingers.bvh"}, 1, {}, {}};
    t.roles = {{"Hips", "hip"}, {"Spine", "abdomen"}, {"Junction", "chest"}, {"Neck", "neck"}, {"Head", "head"},
               {"LeftEye", "leftEye"}, {"RightEye", "rightEye"}};
    SidedAll(&t, "l", "r",
             {{"Shoulder", "*Collar"}, {"UpperArm", "*Shldr"}, {"LowerArm", "*ForeArm"}, {"Hand", "*Hand"},
              {"ThumbMetacarpal", "*Thumb1"}, {"IndexProximal", "*Index1"}, {"LittleIntermediate", "*Pinky2"},
              {"UpperLeg", "*Thigh"}, {"LowerLeg", "*Shin"}, {"Foot", "*Foot"}});
    t.never = {"lButtock", "rButtock"};
    out.push_back(t);
  }
  {
    // Biovision-style CMU: LeftCollar = clavicle, LeftShoulder = upper arm, LeftHip =
    // thigh; CS_BVH is the chest junction above "Chest".
    Table t{"biovision_cmu", {"bvh/makehuman_cmu/10_01_cmu_biovision_style.bvh", "bvh/biovision_classic/debug.bvh"},
            1, {}, {}};
    t.roles = {{"Hips", "Hips"}, {"Spine", "Chest"}, {"Junction", "CS_BVH"}, {"Neck", "Neck"}, {"Head", "Head"}};
    SidedAll(&t, "Left", "Right", biovision);
    out.push_back(t);
  }
  {
    // The classic Biovision example: the arms hang from "Chest" directly.
    Table t{"biovision_example", {"bvh/biovision_classic/example1.bvh"}, 0, {}, {}};
    t.roles = {{"Hips", "Hips"}, {"Junction", "Chest"}, {"Neck", "Neck"}, {"Head", "Head"}};
    SidedAll(&t, "Left", "Right",
             {{"Shoulder", "*Collar"}, {"UpperArm", "*UpArm"}, {"LowerArm", "*LowArm"}, {"Hand", "*Hand"},
              {"UpperLeg", "*UpLeg"}, {"LowerLeg", "*LowLeg"}, {"Foot", "*Foot"}});
    out.push_back(t);
  }
  {
    Table t{"boxing", {"bvh/assimp_boxing/Boxing_Toes.bvh"}, 1, {}, {}};
    t.roles = {{"Hips", "Hips"}, {"Spine", "Ab"}, {"Junction", "Chest"}, {"Neck", "Neck"}, {"Head", "Head"}};
    SidedAll(&t, "Left", "Right", biovision);
    Sided(&t, "Toes", "LeftToes", "RightToes");
    out.push_back(t);
  }
  {
    // Bandai Namco: dummy root, Shoulder_L = clavicle. The zero pose is not a standing
    // figure (every bone along local X), so sides can only come from the names.
    Table t{"bandai",
            {"bvh/bandai_namco/dataset-1_bow_active_001.bvh", "bvh/bandai_namco/dataset-1_dash_normal_001.bvh",
             "bvh/bandai_namco/dataset-1_run_normal_001.bvh", "bvh/bandai_namco/dataset-1_walk_normal_002.bvh",
             "bvh/bandai_namco/dataset-2_wave-left-hand_active_011.bvh"},
            1, {}, {}};
    t.roles = {{"Root", "joint_Root"}, {"Hips", "Hips"}, {"Spine", "Spine"}, {"Junction", "Chest"},
               {"Neck", "Neck"}, {"Head", "Head"}};
    SidedAll(&t, "L", "R",
             {{"Shoulder", "Shoulder_*"}, {"UpperArm", "UpperArm_*"}, {"LowerArm", "LowerArm_*"}, {"Hand", "Hand_*"},
              {"UpperLeg", "UpperLeg_*"}, {"LowerLeg", "LowerLeg_*"}, {"Foot", "Foot_*"}, {"Toes", "Toes_*"}});
    out.push_back(t);
  }
  {
    // MakeHuman default 163/173: "root" is where pelvis.L/R (-> legs) and spine05 meet;
    // upperarm02/lowerarm02/upperleg02/lowerleg02 are second segments; shoulder01 sits
    // between clavicle and upperarm01. Z-up in three files, Y-up in rigging351.
    Table t{"makehuman",
            {"bvh/makehuman_rigs/tpose_default163.bvh", "bvh/makehuman_rigs/benchmark_default163.bvh",
             "bvh/makehuman_rigs/mh-rigging351-benchmark1.bvh", "bvh/makehuman_rigs/face-poseunits_default163.bvh"},
            4, {}, {}};
    t.roles = {{"Hips", "root"}, {"Spine", "spine05"}, {"Junction", "spine01"}, {"Neck", "neck01"},
               {"Head", "head"}, {"Jaw", "jaw"}, {"LeftEye", "eye.L"}, {"RightEye", "eye.R"}};
    SidedAll(&t, "L", "R",
             {{"Shoulder", "clavicle.*"}, {"UpperArm", "upperarm01.*"}, {"LowerArm", "lowerarm01.*"},
              {"Hand", "wrist.*"}, {"ThumbMetacarpal", "finger1-1.*"}, {"IndexProximal", "finger2-1.*"},
              {"LittleDistal", "finger5-3.*"}, {"UpperLeg", "upperleg01.*"}, {"LowerLeg", "lowerleg01.*"},
              {"Foot", "foot.*"}});
    t.never = {"pelvis.L", "pelvis.R", "shoulder01.L", "upperarm02.L", "lowerarm02.R", "upperleg02.L",
               "lowerleg02.R", "breast.L", "metacarpal1.L"};
    t.neck_joints = 3;  // neck01, neck02, neck03
    out.push_back(t);
  }
  {
    // MHX: "__X" dummies above the real X; "Root" is the hips junction and the joint
    // named "Hips" only carries the legs.
    Table t{"mhx", {"bvh/makehuman_rigs/walk1_mhx_dummy.bvh"}, 2, {}, {}};
    t.roles = {{"Hips", "Root"}, {"Spine", "Spine1"}, {"Junction", "Spine3"}, {"Neck", "Neck"},
               {"Head", "Head"}, {"Jaw", "Jaw"}, {"LeftEye", "Eye_L"}, {"RightEye", "Eye_R"}};
    SidedAll(&t, "L", "R",
             {{"Shoulder", "Clavicle_*"}, {"UpperArm", "UpArm_*"}, {"LowerArm", "LoArm_*"}, {"Hand", "Hand_*"},
              {"ThumbMetacarpal", "Thumb1_*"}, {"IndexProximal", "Index1_*"}, {"LittleDistal", "Pinky3_*"},
              {"UpperLeg", "UpLeg_*"}, {"LowerLeg", "LoLeg_*"}, {"Foot", "Foot_*"}, {"Toes", "Toe_*"}});
    t.never = {"__Clavicle_L", "__Clavicle_R", "__UpLeg_L", "__Jaw", "__Eye_L", "__Index1_R", "Hips"};
    out.push_back(t);
  }
  {
    // RobotExpressive: legs branch from "Body"; "Hips" is the first spine joint; the
    // feet are IK-style children of the root "Bone"; no hand joint: Palm1..3 hang off
    // LowerArm, one per finger, and Palm2 (the middle finger's) continues the hand.
    Table t{"robot", {"gltf/quaternius_cc0/RobotExpressive_robot.glb"}, 2, {}, {}};
    t.roles = {{"Hips", "Body"}, {"Spine", "Hips"}, {"Junction", "Torso"}, {"Neck", "Neck"}, {"Head", "Head"}};
    SidedAll(&t, "L", "R", blender);
    SidedAll(&t, "L", "R",
             {{"Hand", "Palm2.*"}, {"ThumbMetacarpal", "Thumb.*"}, {"IndexProximal", "Index.*"},
              {"MiddleIntermediate", "Middle2.*"}});
    t.never = {"PoleTarget.L", "PoleTarget.R", "Palm1.L", "Palm3.R", "RobotArmature"};
    out.push_back(t);
  }
  {
    // Wizard: as RobotExpressive, plus "Fist.L" (a non-joint node) as the hand, the
    // thumb beside it under LowerArm, Weapon.R/Staff and ShoulderPads as accessories.
    Table t{"wizard", {"gltf/quaternius_cc0/Wizard.glb"}, 2, {}, {}};
    t.roles = {{"Root", "Root"}, {"Hips", "Body"}, {"Spine", "Hips"}, {"Junction", "Torso"},
               {"Neck", "Neck"}, {"Head", "Head"}};
    SidedAll(&t, "L", "R", blender);
    SidedAll(&t, "L", "R", {{"Hand", "Fist.*"}, {"ThumbMetacarpal", "Thumb1.*"}});
    t.never = {"Weapon.R", "PoleTarget.L", "PoleTarget.R", "Fist1.L", "Fist2.R"};
    out.push_back(t);
  }
  {
    // girl: "Root" is the hips junction; Palm.L is the hand; IK pole/target helpers.
    Table t{"girl", {"gltf/raylib_cc0/girl.glb"}, 1, {}, {}};
    t.roles = {{"Hips", "Root"}, {"Spine", "LowerSpine"}, {"Junction", "UpperSpine"}, {"Neck", "Neck"},
               {"Head", "Head"}};
    SidedAll(&t, "L", "R", blender);
    Sided(&t, "Hand", "Palm.L", "Palm.R");
    t.never = {"IKLegPole.L", "IKLegTarget.L", "IKLegPole.R", "IKLegTarget.R", "Armature"};
    out.push_back(t);
  }
  {
    // RiggedFigure: numbered chains. arm_joint_*_1 sits 8.8 cm beside the chest centre
    // (the shoulder socket), then 24.5 cm (upper arm) and 18.6 cm (forearm) to the
    // wrist: so _1 is the upper arm, not a clavicle. neck_joint_2 is the leaf at the
    // top of the neck chain: the head. leg_joint_*_5 is the toe.
    Table t{"rigged_figure", {"gltf/khronos_cesium/RiggedFigure.glb"}, 1, {}, {}};
    t.roles = {{"Hips", "torso_joint_1"}, {"Spine", "torso_joint_2"}, {"Junction", "torso_joint_3"},
               {"Neck", "neck_joint_1"}, {"Head", "neck_joint_2"}};
    SidedAll(&t, "L", "R",
             {{"UpperArm", "arm_joint_*_1"}, {"LowerArm", "arm_joint_*_2"}, {"Hand", "arm_joint_*_3"},
              {"UpperLeg", "leg_joint_*_1"}, {"LowerLeg", "leg_joint_*_2"}, {"Foot", "leg_joint_*_3"},
              {"Toes", "leg_joint_*_5"}});
    t.never = {"Z_UP", "Armature"};
    out.push_back(t);
  }
  {
    // CesiumMan (unnamed joints; "#N" = glTF node N). The same layout as RiggedFigure:
    // node 2 (hips) has children 11 (spine), 7 and 3 (legs); 12 (chest) has 19 -> 20
    // (neck, head), 16 -> 17 -> 18 and 13 -> 14 -> 15 (arms). Which side is left, worked
    // out by hand from the node TRS (node pose, world = Y-up after the root matrix):
    // toe node 10 is at x = +0.027 and ankle node 9 at x = -0.005, so the figure faces
    // +X; up is +Y (hips y = 0.68, head y = 1.19); left = up x forward = (0,1,0) x
    // (1,0,0) = (0,0,-1). Leg node 7 is at z = -0.073 and arm node 16 at z = -0.096:
    // both on the left. (RiggedFigure agrees: leg_joint_L_1 has local translation
    // (0.068, 0.004, -0.072) like node 7, arm_joint_L_1 (0.088, ...) like node 16.)
    Table t{"cesium_man", {"gltf/khronos_cesium/CesiumMan_embedded.gltf"}, 1, {}, {}};
    t.roles = {{"Hips", "#2"}, {"Spine", "#11"}, {"Junction", "#12"}, {"Neck", "#19"}, {"Head", "#20"}};
    Sided(&t, "UpperArm", "#16", "#13");
    Sided(&t, "LowerArm", "#17", "#14");
    Sided(&t, "Hand", "#18", "#15");
    Sided(&t, "UpperLeg", "#7", "#3");
    Sided(&t, "LowerLeg", "#8", "#4");
    Sided(&t, "Foot", "#9", "#5");
    Sided(&t, "Toes", "#10", "#6");
    out.push_back(t);
  }
  {
    // greenman: legs hip_L -> leg_L from "root"; the hands hang from body_low directly
    // (the arm junction); body_up carries socket_hat 1.02 above it: the head. No
    // arm chain, no feet.
    Table t{"greenman", {"gltf/raylib_cc0/greenman.glb"}, 0, {}, {}};
    t.roles = {{"Hips", "root"}, {"Junction", "body_low"}, {"Head", "body_up"}};
    SidedAll(&t, "L", "R", {{"Hand", "hand_*"}, {"UpperLeg", "hip_*"}, {"LowerLeg", "leg_*"}});
    t.never = {"socket_hat", "socket_hand_L", "socket_hand_R", "Armature"};
    out.push_back(t);
  }
  return out;
}

// "#N" names glTF node N (CesiumMan has no joint names); else the exact joint name.
inline int Resolve(const Rig& rig, const std::string& name) {
  if (!name.empty() && name[0] == '#') {
    const int node = std::stoi(name.substr(1));
    for (size_t i = 0; i < rig.gltf_node.size(); ++i) {
      if (rig.gltf_node[i] == node) return static_cast<int>(i);
    }
    return -1;
  }
  return rig.skeleton.Find(name);
}

}  // namespace bvhfit::mapping_tables
