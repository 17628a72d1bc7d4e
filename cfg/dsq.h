// Torque DSQ output: one sequence per file, in the byte layout of Torque3D's
// TSShape::exportSequence (ts/tsShapeOldRead.cpp) with saveOldFormat, i.e. version 24,
// which every importSequences since TGE 1.5 accepts (it reads versions 19..smVersion).
// Always version 24, with the nodes in the shape's order and only nodes the shape has
// (DsqNodesForRig): that one file imports the same in TGE/TSE (smVersion 24, which
// refuse newer files) and Torque3D (which reads every version from 19 up to its own, with this
// layout and these flags, and maps nodes by name, so the order costs it nothing). A newer version number
// would only add files old engines refuse, so there is no option for it.
//
// Layout (all little-endian; S32/U32 4 bytes, S16 2 bytes, F32 IEEE-754 single):
//   S32 version (24)
//   S32 node count, then per node: S32 length + bytes of its name (no terminator)
//   S32 0 (legacy object count), S32 0 (objects in the exporting shape)
//   S32 R, then R Quat16 (S16 x,y,z,w = q * 0x7fff): rotation keyframes, node-major
//       (all keyframes of the first node in rotationMatters, then the next node, ...)
//   S32 T, then T x (F32 x,y,z): translation keyframes, node-major over translationMatters
//   S32 0 uniform scales, S32 0 aligned scales, S32 0 arbitrary scales, S32 0 ground frames
//   S32 0 object states
//   S32 1 sequence, its name (S32 length + bytes), then Sequence::write without name index:
//     U32 flags, S32 numKeyframes, F32 duration, S32 priority, S32 firstGroundFrame,
//     S32 numGroundFrames, S32 baseRotation, S32 baseTranslation, S32 baseScale,
//     S32 baseObjectState, S32 baseDecalState, S32 firstTrigger, S32 numTriggers,
//     F32 toolBegin, then 8 integer sets (rotation, translation, scale, decals, ifl, vis,
//     frame, matFrame matters), each `S32 0, S32 n, n x U32 bits` (bit i of word i/32 is
//     member i; n = index of the last non-zero word + 1)
//   S32 0 triggers
//
// Rotations: Torque's QuatF::setMatrix builds the TRANSPOSE of the standard
// quaternion-to-matrix, so the Torque quaternion of a local rotation X is the standard
// quaternion of X^T, i.e. the conjugate (../shared/docs/cfg-format.md).
#pragma once

#include <string>
#include <vector>

#include "cfg/apply.h"
#include "src/rig.h"
#include "src/status.h"

namespace bvhfit {

// Torque's TSShape sequence flags (tsShape.h).
constexpr unsigned kDsqFlagBlend = 1u << 3;
constexpr unsigned kDsqFlagCyclic = 1u << 4;
constexpr int kDsqVersion = 24;
// TSIntegerSet holds 32 * 64 members in Torque3D (32 * 32 in the old exporter library).
constexpr int kDsqMaxNodes = 1024;

struct DsqOptions {
  // The sequence's name in Torque (1..254 bytes: TSShape::readName rejects others).
  std::string sequence_name;
  // Cyclic: Torque plays keyframe N-1 -> 0 as one more interval, so duration = N * frame time.
  // One-shot: duration = (N - 1) * frame time (one frame time for a single keyframe).
  bool cyclic = false;
  // Blend: every keyframe is stored relative to the motion's first frame, as Torque's
  // TSShape::setSequenceBlend(seq, true, seq, 0) does (keyframe = ref^-1 * frame), so
  // the sequence adds onto whatever plays underneath it.
  bool blend = false;
  int priority = 5;  // AppSequence::getPriority's default
};

// One node of the sequence: the motion node it carries, its name in Torque's shape, and
// the local transform the shape holds for it (Torque keeps that wherever the sequence has
// no track for the node).
struct DsqNode {
  int motion_node = 0;
  std::string name;
  Transform shape_default;  // parent_from_node, target units
};

// The sequence's nodes for `rig`: every rig node that Torque's shape of the same file has
// (src/torque_names.h), under Torque's names and in the shape's node order, with the
// shape's node TRS as default. Shape order matters to TGE/TSE (DSQ version 24 and below):
// their importSequences remaps which nodes a sequence animates but copies the keyframe
// arrays as stored, so keyframes land on the right nodes only when the file's nodes are
// in the shape's order; and they refuse a file naming a node the shape does not have.
// Torque3D maps every keyframe by name and reads either. Rig nodes the shape lacks (a
// glTF node outside the scene assimp loads) cannot be animated in Torque and are left out.
Status DsqNodesForRig(const Rig& rig, std::vector<DsqNode>* nodes);

// Which node tracks the file stores, as indices into the DsqNode list. Rotations: every
// node. Translations: the motion's root-translation carrier (motion.translation_node,
// the node the cfg's root line moves; the same node the .bvh and .glb outputs move) and
// every node whose translation differs from its shape default in some frame by more
// than 1e-6 of (1 + its length): Torque takes a node without a translation track from
// the shape, which is the file's node TRS, not the rig's rest when that came from the
// bind pose.
struct DsqTracks {
  std::vector<int> rotation_nodes;
  std::vector<int> translation_nodes;
};
DsqTracks ChooseDsqTracks(const std::vector<DsqNode>& nodes, const TargetMotion& motion);

// Encodes `motion` (parent_from_joint per node and frame, target units, the rig's axes)
// for `nodes`, in their order. A one-frame motion gets two identical keyframes: Torque's
// playback (TSThread::selectKeyframes) always reads the keyframe after the current one,
// and its own loader gives sequences under two keyframes no animated nodes.
Status EncodeDsq(const std::vector<DsqNode>& nodes, const TargetMotion& motion, const DsqOptions& options,
                 std::string* bytes);

// EncodeDsq, then an atomic write to `path`. An empty sequence_name becomes the file's stem.
Status WriteDsqFile(const std::string& path, const std::vector<DsqNode>& nodes, const TargetMotion& motion,
                    const DsqOptions& options);

}  // namespace bvhfit
