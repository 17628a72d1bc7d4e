// VRM Animation output (.vrma): a glTF binary with the `VRMC_vrm_animation` extension
// (vrm-c/vrm-specification, specification/VRMC_vrm_animation-1.0) holding the source clip
// on a humanoid that any VRM avatar can play. No target rig is involved.
//
// The file's nodes are the source's humanoid bones (the mapping heuristics' roles, VRM 1.0
// names: heuristics/mapping.h AnalyseSkeleton), named after the source joints, nested as
// VRM nests them (each bone under its nearest present VRM parent). Their rest is the VRM
// T-pose the spec requires, with every node's rotation identity, so that a key is the
// same rotation in the world-aligned normalized humanoid that three-vrm and UniVRM drive:
//
//   N_b(t) = S_b(t) * W_b(t) * T_b^-1   world rotation of bone b away from its T-pose
//   key_b(t) = N_parent(b)(t)^-1 * N_b(t)   (the hips: N_hips(t))
//
// where W_b(t) is the source joint's world rotation at frame t (its zero-pose rotation is
// identity, src/bvh.h), S_b(t) the shortest turn that points the bone at the next bone of
// its chain again when unmapped joints between them moved it (identity otherwise), and T_b the world rotation that brings the source's zero pose to
// the T-pose at b: first H, the turn of the hips frame (left = left hip minus right hip,
// up = hips toward the spine) onto (+X, +Y) (VRM 1.0 faces +Z, left is +X), then the
// shortest turn of the bone's segment (toward the next bone of its chain) onto its T-pose
// direction: +Y along the spine and neck, +X/-X along the left/right arm and fingers, -Y
// along the legs. Feet, toes, thumbs and the jaw are not aimed: they take the T of the
// bone they hang from, so they keep the source's rest relation to it (a T-pose says
// nothing about a foot's angle, and aiming a foot flat would tip every avatar's toes).
// So a source in A-pose (Daz, Bandai) is brought to the T-pose, and a CMU T-pose is kept.
// World directions are kept: a source that faces -Z plays facing -Z.
//
// Hips translation: the source hips' world position in metres, its height measured from
// the source's floor (the lowest joint or End Site over the clip); the hips' rest height is
// its height above the T-posed figure's lowest point, so clients that scale the translation
// by the ratio of hips heights (three-vrm-animation) put the feet on their floor.
// Expressions and lookAt are absent. One key per source frame, LINEAR.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "src/bvh.h"
#include "src/conventions.h"
#include "src/status.h"

namespace bvhfit::app {

struct VrmaBone {
  std::string label;           // VRM 1.0 humanoid bone name ("leftUpperArm")
  int source_joint = -1;       // index into RawBvh::joints
  int parent = -1;             // index into VrmaRig::bones; -1 for the hips
  Quat world_tpose_from_rest;  // T_b above: world rotation taking the zero pose to the T-pose here
  Vec3 rest_translation_m;     // the node's translation in its parent (T-pose), metres
  bool aimed = false;          // its segment was turned onto a T-pose direction
  // The joint its segment ends at when that is another bone's joint (else -1), and the
  // segment at rest (world, source units): unmapped joints between the two (CMU's Neck1)
  // move that end, so each frame turns the bone by the shortest rotation that points it
  // there again (their turn composed into this bone, as VRM has no node for them).
  int tail_joint = -1;
  Vec3 rest_segment = Vec3::Zero();
  std::string how;             // what decided T_b (the segment aimed at, or whose T it takes)
};

// The humanoid a .vrma holds: bones in VRM order (parent < index, hips first).
struct VrmaRig {
  std::vector<VrmaBone> bones;
  double metres_per_unit = 1.0;
  std::string scale_note;       // how metres_per_unit was chosen
  double floor_height = 0.0;    // source units: the source's floor (world Y) under the hips translation
  double hips_rest_height = 0.0;  // source units: hips above the T-posed figure's lowest point
};

struct VrmaOptions {
  // 0: auto: the length unit (m, dm, cm, mm, inch) that makes the hips a human 0.6..1.3 m
  // high, nearest 0.95 m; else the scale that makes them 0.95 m.
  double metres_per_unit = 0.0;
  // Non-empty: only these profile roles ("LeftUpperArm") become bones, besides the ones VRM
  // requires: a VRM avatar's own bones (`retarget SOURCE AVATAR.vrm -o OUT.vrma`), so that no
  // bone's key is relative to a parent the avatar lacks (clients drop such tracks, and a
  // child of a dropped bone would turn from the wrong parent).
  std::vector<std::string> only_roles;
};

// The VRM 1.0 bone name of a profile role (heuristics/mapping.h): "LeftUpperArm" -> "leftUpperArm".
std::string VrmLabelOfRole(const std::string& role);

// The VRM humanoid bones VRMC_vrm requires; a .vrma without one of them is refused.
const std::vector<std::string>& RequiredVrmBones();

// Recognises the humanoid in a Y-up source (src/bvh_axes.h ApplySourceUp done) and
// fixes each bone's T-pose. Errors name the file and the VRM bones that were not found.
Status BuildVrmaRig(const RawBvh& source, const std::string& source_path, const VrmaOptions& options,
                    VrmaRig* out);

// One frame: `key_rotation[i]` for bones[i] (see the header comment), and the hips'
// translation in metres.
void VrmaFrame(const RawBvh& source, const VrmaRig& rig, std::int64_t frame, std::vector<Transform>* world_scratch,
               std::vector<Quat>* key_rotation, Vec3* hips_translation_m);

// Writes the clip as a .vrma (GLB) through a temporary file; `animation_name` names
// the animation. Values must fit float32 (refused naming the bone and frame).
Status WriteVrma(const std::string& out_path, const RawBvh& source, const VrmaRig& rig,
                 const std::string& animation_name);

// One line per bone for the command's summary: label, source joint, how T was chosen.
std::string VrmaSummary(const RawBvh& source, const VrmaRig& rig);

}  // namespace bvhfit::app
