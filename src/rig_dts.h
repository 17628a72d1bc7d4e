// Torque .dts shapes as target rigs: the node tree Torque animates (names, parents,
// default rotations and translations), read the way TSShape::read lays the file out
// (Torque3D ts/tsShape.cpp read + assembleShape, ts/tsShapeAlloc.cpp guards).
//
// File (little-endian):
//   U32 version word: low byte = DTS version, high 16 bits = exporter version
//   U32 sizeMemBuffer, startU16, startU8 (in dwords)
//   sizeMemBuffer dwords: the 32-bit stream [0, startU16), the 16-bit stream
//   [startU16, startU8) and the 8-bit stream [startU8, sizeMemBuffer), each padded to dwords
//   then sequences and the material list (not read here: a rig needs neither).
// assembleShape reads the three streams in step. Each "guard" reads one S32, one S16 and
// one S8 (one from each stream), and they must equal the guard counter 0, 1, 2, ...
// Read here, in order (versions 23..28):
//   32: node count, object, decal, sub-shape, IFL counts; node rotation, translation,
//       uniform, aligned, arbitrary scale counts; ground frames (v > 23); object state,
//       decal state, trigger, detail, mesh and name counts; smallest visible size and
//       detail. guard 0
//   32: radius, tube radius, centre (3), bounds (6). guard 1
//   32: nodes, 5 x S32 each (name index, parent index, first object, first child, next
//       sibling). guard 2
//   32: objects (6 each). guard 3. decals (5 each). guard 4. IFL materials (5 each). guard 5
//   32: sub-shape first node, first object, first decal. guard 6. Their counts. guard 7
//   16: default rotations, Quat16 (S16 x, y, z, w = q * 32767) per node
//   32: default translations, 3 x F32 per node; then the shape's own node translation and
//   16: rotation keyframes. guard 8
// The rest of the 32/16-bit data (scales, ground frames, object states, triggers,
// details, meshes) is not needed. Names are the last thing in the 8-bit stream: numNames
// zero-terminated strings between the guard after the meshes and the final guard, whose
// value is the last dword of the 32-bit stream. They are found from the end of the stream
// (the meshes before them have a layout of their own per mesh type), and the byte before
// the first name must be the guard before it; a file where that is ambiguous is refused.
//
// Rotations: Torque's quaternion of a rotation X is the standard quaternion of X^T (its
// QuatF::setMatrix builds the transpose; ../shared/docs/cfg-format.md), so the rig's
// parent_from_node rotation is the conjugate of the decoded Quat16. An all-zero Quat16 is
// identity (what Torque's setMatrix makes of it); others are normalised.
//
// Versions: 23..28 (TGE/TSE write 24, Torque3D 26..28). Below 23 skins are stored apart
// from meshes with more data after the names; 29 and later encrypt the streams. Both are
// refused with a message. Node order: a node's parent must come before it (every
// exporter and Torque's own loader write nodes depth-first); other orders are refused.
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "src/rig.h"
#include "src/status.h"

namespace bvhfit {

constexpr int kDtsMinVersion = 23;
constexpr int kDtsMaxVersion = 28;

struct DtsSkeleton {
  int version = 0;
  int exporter_version = 0;
  std::vector<std::string> names;       // per node, Torque's node name
  std::vector<int> parents;             // per node, kNoParent for roots
  std::vector<Transform> default_local; // parent_from_node, the shape's units and axes
};

// Parses `bytes` (the whole file); errors name `path`, the stream and what was expected.
Status ParseDtsSkeleton(std::string_view bytes, const std::string& path, DtsSkeleton* out);

// Reads a .dts file as a Rig (format "dts", rest = the default transforms).
Status LoadDtsRig(const std::string& path, Rig* out);

}  // namespace bvhfit
