// Torque DSQ output: one sequence per file, in the byte layout of Torque3D's
// TSShape::exportSequence (ts/tsShapeOldRead.cpp) with saveOldFormat, i.e. version 24,
// which every importSequences since TGE 1.5 accepts (it reads versions 19..smVersion).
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

// Which node tracks the file stores. Rotations: every node (the TargetMotion gives a local
// rotation for each). Translations: node 0 (the root, as Torque's importer animates) and any
// other node whose translation moves by more than 1e-6 target units during the motion
// (a glTF rig whose skinned root sits under an Armature node).
struct DsqTracks {
  std::vector<int> rotation_nodes;
  std::vector<int> translation_nodes;
};
DsqTracks ChooseDsqTracks(const TargetMotion& motion);

// Encodes `motion` (parent_from_joint per node and frame, target units, the rig's axes)
// for the nodes named `node_names` (the rig's order; motion.num_nodes entries).
Status EncodeDsq(const std::vector<std::string>& node_names, const TargetMotion& motion,
                 const DsqOptions& options, std::string* bytes);

// EncodeDsq, then an atomic write to `path`. An empty sequence_name becomes the file's stem.
Status WriteDsqFile(const std::string& path, const std::vector<std::string>& node_names,
                    const TargetMotion& motion, const DsqOptions& options);

}  // namespace bvhfit
