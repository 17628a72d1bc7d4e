// Bone-name analysis for the mapping heuristics: normalisation (namespaces, tool
// prefixes, case and separators), side tokens, and a coarse "kind" per name. The
// kind is only a hint; heuristics/body_layout.cpp decides the final humanoid role
// from the kind together with the joint's place in the hierarchy.
#pragma once

#include <string>
#include <vector>

namespace bvhfit {

enum class BoneSide { kNone, kLeft, kRight };

// What a name says about a joint, before topology. Kinds that end in "Ambiguous" or
// "Generic" need the hierarchy to become a role.
enum class BoneKind {
  kUnknown,
  kContainer,      // Armature, Z_UP, Scene: scene-graph holders, never a bone
  kRoot,           // Root, joint_Root, Bip01 (3ds Max COM): above the hips
  kHips,           // Hips, hip, pelvis (unsided)
  kTorso,          // spine, abdomen, chest, torso, lowerback, body_low, ...
  kNeck,
  kHead,
  kEye,
  kJaw,
  kShoulder,           // collar, clavicle: always the shoulder girdle
  kShoulderAmbiguous,  // "shoulder": clavicle (CMU, Mixamo, Bandai) or upper arm (Biovision, SL)
  kUpperArm,
  kLowerArm,
  kHand,
  kArmGeneric,     // arm_joint_L_2: an arm joint whose place comes from the chain
  kFinger,         // finger_id says which
  kUpperLeg,
  kLowerLeg,
  kFoot,
  kToes,
  kLegGeneric,     // leg_joint_L_3
  kPelvisSide,     // pelvis.L, lButtock: between hips and thigh, no humanoid role
  kExtraKnown,     // metacarpals, single toes, breast, tongue, face: real but unmapped
  kHelper,         // Nub/End, twist, roll, __dummy, HipJoint: skip this joint only
  kAccessory,      // IK pole/target, socket, weapon, pad, staff: skip it and its subtree
  kNonHumanoid,    // tail, wing: skipped, noted
};
const char* BoneKindName(BoneKind kind);

struct BoneNameInfo {
  std::string raw;
  std::vector<std::string> tokens;  // lower-case tokens after prefixes and side removal
  std::string word;                 // alphabetic tokens joined ("upleg", "forearm")
  std::vector<int> numbers;         // numeric tokens in order ("finger2-1" -> 2, 1)
  BoneSide side = BoneSide::kNone;
  BoneKind kind = BoneKind::kUnknown;
  int finger = -1;                  // 0 thumb, 1 index, 2 middle, 3 ring, 4 little
  std::string why;                  // the rule that decided the kind, for reasons
  std::string affix_stripped;       // the skeleton-wide prefix/suffix cut before matching ("" none)
  // The word may name the joint above the part its kind says: a bare "leg" is the shin
  // in CMU ("LeftLeg") but the hip joint, so the thigh, in joint-named rigs ("Left leg"
  // above "Left knee"). Chains may move it one part up (heuristics/body_layout.cpp).
  bool weak = false;
  // Control-style name (IK, CTRL, pole, target, MASTER, handle, locator): loses against
  // any other candidate for the same part.
  bool control = false;
};

// A prefix and suffix that most names of one skeleton share ("mixamorig:", "J_Bip_",
// "CC_Base_", "Bip01 ", "_Armature", "_jnt", "_bind"): cut at a token boundary, shared
// by more than half of at least three names, carrying no anatomy and no side.
struct NameAffixes {
  std::string prefix;
  std::string suffix;
};
NameAffixes DetectCommonAffixes(const std::vector<std::string>& names);

// Splits camelCase, '_', '.', '-', ' ', ':' and letter/digit boundaries; lower-cases.
std::vector<std::string> TokenizeBoneName(const std::string& name);

BoneNameInfo AnalyseBoneName(const std::string& name);
// As above after cutting `affixes` (when the name carries them and something is left).
BoneNameInfo AnalyseBoneName(const std::string& name, const NameAffixes& affixes);

}  // namespace bvhfit
