// Name normalisation and classification: one expectation per convention, written
// from each convention's published bone list (Mixamo, Unreal Mannequin, VRM, 3ds Max
// Biped, Second Life, Daz Genesis, Rigify, Torque examples) and from the real files.
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "heuristics/bone_names.h"
#include "heuristics/mapping.h"

namespace bvhfit {
namespace {

TEST(MappingNamesTest, TokenizerSplitsCamelCaseSeparatorsAndDigits) {
  EXPECT_EQ(TokenizeBoneName("LeftUpLeg"), (std::vector<std::string>{"left", "up", "leg"}));
  EXPECT_EQ(TokenizeBoneName("LHipJoint"), (std::vector<std::string>{"l", "hip", "joint"}));
  EXPECT_EQ(TokenizeBoneName("upperleg01.L"), (std::vector<std::string>{"upperleg", "01", "l"}));
  EXPECT_EQ(TokenizeBoneName("Bip01 L Thigh"), (std::vector<std::string>{"bip", "01", "l", "thigh"}));
  EXPECT_EQ(TokenizeBoneName("finger2-1.R"), (std::vector<std::string>{"finger", "2", "1", "r"}));
  EXPECT_EQ(TokenizeBoneName("CS_BVH"), (std::vector<std::string>{"cs", "bvh"}));
  EXPECT_EQ(TokenizeBoneName("mixamorig:LeftHandIndex1"),
            (std::vector<std::string>{"mixamorig", "left", "hand", "index", "1"}));
}

struct Case {
  const char* name;
  BoneKind kind;
  BoneSide side;
  int finger = -1;
};

constexpr BoneSide L = BoneSide::kLeft, R = BoneSide::kRight, N = BoneSide::kNone;

TEST(MappingNamesTest, ShortSidesGluedToABodyWord) {
  // "lhip"/"rknee" read as side + word; "ring", "root", "leg" are words, not sides.
  EXPECT_EQ(AnalyseBoneName("lhip").side, BoneSide::kLeft);
  EXPECT_EQ(AnalyseBoneName("lhip").kind, BoneKind::kUpperLeg);
  EXPECT_EQ(AnalyseBoneName("rknee").side, BoneSide::kRight);
  EXPECT_EQ(AnalyseBoneName("rknee").kind, BoneKind::kLowerLeg);
  EXPECT_EQ(AnalyseBoneName("lwrist").kind, BoneKind::kHand);
  EXPECT_EQ(AnalyseBoneName("ring1").side, BoneSide::kNone);
  EXPECT_EQ(AnalyseBoneName("root").side, BoneSide::kNone);
  EXPECT_EQ(AnalyseBoneName("leg").side, BoneSide::kNone);
}

TEST(MappingNamesTest, WeakAndControlNames) {
  EXPECT_TRUE(AnalyseBoneName("Left leg").weak);       // the hip joint in MMD, the shin in CMU
  EXPECT_FALSE(AnalyseBoneName("Left knee").weak);
  EXPECT_FALSE(AnalyseBoneName("LeftLowerLeg").weak);
  EXPECT_TRUE(AnalyseBoneName("MASTER").control);
  EXPECT_TRUE(AnalyseBoneName("root_ctrl").control);
  EXPECT_TRUE(AnalyseBoneName("IK_foot.L").control);
  EXPECT_FALSE(AnalyseBoneName("Head").control);
}

TEST(MappingNamesTest, ConventionsClassify) {
  const std::vector<Case> cases = {
      // CMU MotionBuilder-friendly
      {"Hips", BoneKind::kHips, N}, {"LHipJoint", BoneKind::kHelper, L}, {"LeftUpLeg", BoneKind::kUpperLeg, L},
      {"LeftLeg", BoneKind::kLowerLeg, L}, {"RightFoot", BoneKind::kFoot, R}, {"LeftToeBase", BoneKind::kToes, L},
      {"LowerBack", BoneKind::kTorso, N}, {"Spine1", BoneKind::kTorso, N}, {"Neck1", BoneKind::kNeck, N},
      {"LeftShoulder", BoneKind::kShoulderAmbiguous, L}, {"LeftArm", BoneKind::kUpperArm, L},
      {"LeftForeArm", BoneKind::kLowerArm, L}, {"RThumb", BoneKind::kFinger, R, 0},
      {"LeftHandIndex1", BoneKind::kFinger, L, 1}, {"LFingers", BoneKind::kFinger, L, 2},
      // CMU Daz/Poser
      {"hip", BoneKind::kHips, N}, {"abdomen", BoneKind::kTorso, N}, {"lThigh", BoneKind::kUpperLeg, L},
      {"rShldr", BoneKind::kUpperArm, R}, {"lCollar", BoneKind::kShoulder, L}, {"lForeArm", BoneKind::kLowerArm, L},
      {"rShin", BoneKind::kLowerLeg, R}, {"lButtock", BoneKind::kPelvisSide, L}, {"rMid1", BoneKind::kFinger, R, 2},
      {"lPinky2", BoneKind::kFinger, L, 4}, {"leftEye", BoneKind::kEye, L},
      // Biovision
      {"LeftHip", BoneKind::kUpperLeg, L}, {"LeftKnee", BoneKind::kLowerLeg, L}, {"LeftAnkle", BoneKind::kFoot, L},
      {"LeftCollar", BoneKind::kShoulder, L}, {"LeftUpArm", BoneKind::kUpperArm, L},
      {"LeftLowArm", BoneKind::kLowerArm, L}, {"LeftLowLeg", BoneKind::kLowerLeg, L},
      {"LeftElbow", BoneKind::kLowerArm, L}, {"RightWrist", BoneKind::kHand, R}, {"Ab", BoneKind::kTorso, N},
      // Mixamo
      {"mixamorig:Hips", BoneKind::kHips, N}, {"mixamorig:LeftUpLeg", BoneKind::kUpperLeg, L},
      {"mixamorig:RightHandThumb1", BoneKind::kFinger, R, 0}, {"mixamorig:HeadTop_End", BoneKind::kHelper, N},
      {"mixamorig:LeftToe_End", BoneKind::kHelper, L}, {"mixamorig:Spine2", BoneKind::kTorso, N},
      // MakeHuman default
      {"upperleg01.L", BoneKind::kUpperLeg, L}, {"lowerleg02.R", BoneKind::kLowerLeg, R},
      {"spine05", BoneKind::kTorso, N}, {"clavicle.L", BoneKind::kShoulder, L},
      {"shoulder01.L", BoneKind::kShoulderAmbiguous, L}, {"upperarm01.L", BoneKind::kUpperArm, L},
      {"lowerarm01.L", BoneKind::kLowerArm, L}, {"wrist.L", BoneKind::kHand, L}, {"pelvis.L", BoneKind::kPelvisSide, L},
      {"finger1-2.R", BoneKind::kFinger, R, 0}, {"finger5-3.L", BoneKind::kFinger, L, 4},
      {"metacarpal2.L", BoneKind::kExtraKnown, L}, {"toe3-1.L", BoneKind::kExtraKnown, L},
      {"root", BoneKind::kRoot, N}, {"eye.R", BoneKind::kEye, R}, {"tongue03", BoneKind::kExtraKnown, N},
      {"orbicularis03.L", BoneKind::kExtraKnown, L},
      // MHX
      {"__Clavicle_L", BoneKind::kHelper, L}, {"UpArm_L", BoneKind::kUpperArm, L}, {"LoArm_R", BoneKind::kLowerArm, R},
      {"LoLeg_L", BoneKind::kLowerLeg, L}, {"Toe_R", BoneKind::kToes, R},
      // Bandai Namco
      {"joint_Root", BoneKind::kRoot, N}, {"UpperLeg_L", BoneKind::kUpperLeg, L},
      {"Shoulder_R", BoneKind::kShoulderAmbiguous, R}, {"Toes_L", BoneKind::kToes, L},
      // Blender / Rigify
      {"DEF-thigh.L", BoneKind::kUpperLeg, L}, {"DEF-upper_arm.R", BoneKind::kUpperArm, R},
      {"DEF-forearm.L", BoneKind::kLowerArm, L}, {"DEF-f_index.01.L", BoneKind::kFinger, L, 1},
      {"ORG-shin.R", BoneKind::kLowerLeg, R}, {"MCH-thigh_ik.L", BoneKind::kAccessory, L}, {"MCH-spine.002", BoneKind::kHelper, N},
      {"DEF-palm.01.L", BoneKind::kExtraKnown, L}, {"DEF-breast.L", BoneKind::kExtraKnown, L},
      // Unreal Mannequin
      {"pelvis", BoneKind::kHips, N}, {"spine_01", BoneKind::kTorso, N}, {"thigh_l", BoneKind::kUpperLeg, L},
      {"calf_r", BoneKind::kLowerLeg, R}, {"ball_l", BoneKind::kToes, L}, {"clavicle_l", BoneKind::kShoulder, L},
      {"upperarm_l", BoneKind::kUpperArm, L}, {"lowerarm_r", BoneKind::kLowerArm, R}, {"hand_l", BoneKind::kHand, L},
      {"upperarm_twist_01_l", BoneKind::kHelper, L}, {"ik_foot_root", BoneKind::kAccessory, N},
      {"ik_hand_gun", BoneKind::kAccessory, N}, {"pinky_02_r", BoneKind::kFinger, R, 4},
      // Unity / VRM humanoid
      {"J_Bip_C_Hips", BoneKind::kHips, N}, {"J_Bip_L_UpperLeg", BoneKind::kUpperLeg, L},
      {"J_Bip_R_LowerArm", BoneKind::kLowerArm, R}, {"J_Bip_C_UpperChest", BoneKind::kTorso, N},
      {"J_Bip_L_Little2", BoneKind::kFinger, L, 4}, {"J_Sec_Hair1_01", BoneKind::kAccessory, N},
      {"J_Adj_L_FaceEye", BoneKind::kHelper, L},
      // 3ds Max Biped and the Torque examples
      {"Bip01", BoneKind::kRoot, N}, {"Bip01 Pelvis", BoneKind::kHips, N}, {"Bip01 L Thigh", BoneKind::kUpperLeg, L},
      {"Bip01 R Calf", BoneKind::kLowerLeg, R}, {"Bip01 L UpperArm", BoneKind::kUpperArm, L},
      {"Bip01 L Forearm", BoneKind::kLowerArm, L}, {"Bip01 R Clavicle", BoneKind::kShoulder, R},
      {"Bip01 L Toe0", BoneKind::kToes, L}, {"Bip01 HeadNub", BoneKind::kHelper, N},
      {"Bip01 L Finger0", BoneKind::kFinger, L, 0}, {"Bip01 L Finger21", BoneKind::kFinger, L, 2},
      {"Bip001 R Foot", BoneKind::kFoot, R}, {"RThigh", BoneKind::kUpperLeg, R}, {"LCalf", BoneKind::kLowerLeg, L},
      // Quaternius / raylib
      {"UpperLeg.L", BoneKind::kUpperLeg, L}, {"LowerArm.R", BoneKind::kLowerArm, R}, {"Abdomen", BoneKind::kTorso, N},
      {"Torso", BoneKind::kTorso, N}, {"Palm.L", BoneKind::kHand, L}, {"Palm2.L", BoneKind::kExtraKnown, L},
      {"Fist.R", BoneKind::kHand, R}, {"PoleTarget.L", BoneKind::kAccessory, L},
      {"IKLegPole.R", BoneKind::kAccessory, R}, {"IKLegTarget.L", BoneKind::kAccessory, L},
      {"Weapon.R", BoneKind::kAccessory, R}, {"ShoulderPad.L", BoneKind::kAccessory, L},
      {"Wizard_Staff", BoneKind::kAccessory, N}, {"RobotArmature", BoneKind::kContainer, N},
      {"LowerSpine", BoneKind::kTorso, N},
      // Second Life
      {"mPelvis", BoneKind::kHips, N}, {"mHipLeft", BoneKind::kUpperLeg, L}, {"mKneeLeft", BoneKind::kLowerLeg, L},
      {"mAnkleRight", BoneKind::kFoot, R}, {"mCollarLeft", BoneKind::kShoulder, L},
      {"mShoulderLeft", BoneKind::kShoulderAmbiguous, L}, {"mElbowRight", BoneKind::kLowerArm, R},
      {"mWristLeft", BoneKind::kHand, L}, {"mTorso", BoneKind::kTorso, N},
      // Daz Genesis
      {"lThighBend", BoneKind::kUpperLeg, L}, {"lThighTwist", BoneKind::kHelper, L}, {"lShin", BoneKind::kLowerLeg, L},
      {"lShldrBend", BoneKind::kUpperArm, L}, {"rShldrTwist", BoneKind::kHelper, R},
      {"lForearmBend", BoneKind::kLowerArm, L}, {"abdomenLower", BoneKind::kTorso, N},
      {"chestUpper", BoneKind::kTorso, N}, {"neckLower", BoneKind::kNeck, N}, {"lMetatarsals", BoneKind::kExtraKnown, L},
      // RiggedFigure, greenman, Fox
      {"torso_joint_1", BoneKind::kTorso, N}, {"leg_joint_L_1", BoneKind::kLegGeneric, L},
      {"arm_joint_R_3", BoneKind::kArmGeneric, R}, {"neck_joint_2", BoneKind::kNeck, N},
      {"body_low", BoneKind::kTorso, N}, {"hip_L", BoneKind::kUpperLeg, L}, {"leg_R", BoneKind::kLowerLeg, R},
      {"socket_hand_L", BoneKind::kAccessory, L}, {"socket_hat", BoneKind::kAccessory, N},
      {"b_Tail02_013", BoneKind::kNonHumanoid, N}, {"b_Hip_01", BoneKind::kHips, N},
      {"Z_UP", BoneKind::kContainer, N}, {"Armature", BoneKind::kContainer, N},
      // Unknown stays unknown (inserted helpers in the property tests use such names).
      {"Bone.017", BoneKind::kUnknown, N}, {"grp_offset", BoneKind::kUnknown, N}, {"joint_7", BoneKind::kUnknown, N},
      {"node_21", BoneKind::kUnknown, N}, {"CS_BVH", BoneKind::kUnknown, N},
  };
  for (const Case& c : cases) {
    const BoneNameInfo info = AnalyseBoneName(c.name);
    EXPECT_EQ(info.kind, c.kind) << c.name << ": got " << BoneKindName(info.kind) << " (" << info.why << ")";
    EXPECT_EQ(info.side, c.side) << c.name;
    if (c.kind == BoneKind::kFinger) {
      EXPECT_EQ(info.finger, c.finger) << c.name;
    }
  }
}

TEST(MappingNamesTest, ProfileHasGodotsRolesAndParents) {
  const std::vector<HumanoidRole>& p = HumanoidProfile();
  EXPECT_EQ(p.size(), 56u);  // Godot's SkeletonProfileHumanoid: 56 bones
  for (const HumanoidRole& r : p) {
    if (r.name == "Root") {
      EXPECT_EQ(r.parent, "");
    } else {
      EXPECT_GE(HumanoidRoleIndex(r.parent), 0) << r.name << " has parent " << r.parent;
      EXPECT_LT(HumanoidRoleIndex(r.parent), HumanoidRoleIndex(r.name)) << "parents come first";
    }
  }
  EXPECT_EQ(p[HumanoidRoleIndex("LeftLowerLeg")].parent, "LeftUpperLeg");
  EXPECT_EQ(p[HumanoidRoleIndex("RightThumbProximal")].parent, "RightThumbMetacarpal");
  EXPECT_EQ(p[HumanoidRoleIndex("LeftLittleProximal")].parent, "LeftHand");
  EXPECT_EQ(p[HumanoidRoleIndex("LeftShoulder")].parent, "UpperChest");
  EXPECT_EQ(HumanoidRoleIndex("LeftIndexMetacarpal"), -1);
  int fingers_left = 0;
  for (const HumanoidRole& r : p) {
    if (r.name.rfind("Left", 0) == 0 &&
        (r.name.find("Thumb") != std::string::npos || r.name.find("Index") != std::string::npos ||
         r.name.find("Middle") != std::string::npos || r.name.find("Ring") != std::string::npos ||
         r.name.find("Little") != std::string::npos)) {
      ++fingers_left;
    }
  }
  EXPECT_EQ(fingers_left, 15);
}

}  // namespace
}  // namespace bvhfit
