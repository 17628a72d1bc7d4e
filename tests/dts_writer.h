// A minimal Torque .dts writer for the tests: a shape of nodes only (no objects, meshes,
// details or sequences), laid out as Torque3D's TSShape::write / disassembleShape lays a
// shape out, so src/rig_dts.h reads files made the engine's way rather than its own.
//   U32 version | exporter << 16; U32 size, 16-bit start, 8-bit start (dwords)
//   the 32/16/8-bit streams, each padded to whole dwords, with a guard (counter 0, 1, ...
//   one value in each stream) after each section disassembleShape guards
//   S32 0 sequences; the material list (U8 1 = binary version, S32 0 materials)
// Rotations are written as Torque's Quat16 of the conjugate (Torque's quaternion of X is
// the standard one of X^T; ../shared/docs/cfg-format.md).
#pragma once

#include <cmath>
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include "src/conventions.h"
#include "src/rig.h"
#include "src/torque_names.h"

namespace bvhfit::testing {

struct DtsWriterNode {
  std::string name;
  int parent = -1;
  Transform local;  // parent_from_node
};

class DtsStreams {
 public:
  void Put32(std::int32_t v) { s32.push_back(v); }
  void PutF32(double v) {
    const float f = static_cast<float>(v);
    std::int32_t bits = 0;
    std::memcpy(&bits, &f, sizeof bits);
    s32.push_back(bits);
  }
  void Put16(std::int16_t v) { s16.push_back(v); }
  void Put8(std::int8_t v) { s8.push_back(v); }
  void Guard() {
    Put32(guard);
    Put16(static_cast<std::int16_t>(guard));
    Put8(static_cast<std::int8_t>(guard));
    ++guard;
  }
  std::vector<std::int32_t> s32;
  std::vector<std::int16_t> s16;
  std::vector<std::int8_t> s8;
  std::int32_t guard = 0;
};

inline void AppendU32(std::string* out, std::uint32_t v) {
  for (int k = 0; k < 4; ++k) out->push_back(static_cast<char>((v >> (8 * k)) & 0xFF));
}

inline std::int16_t DtsQuat16Component(double v) {
  return static_cast<std::int16_t>(std::lround(std::max(-1.0, std::min(1.0, v)) * 32767.0));
}

// Stand-in for the mesh section, which the rig reader does not parse: `guards` more guard
// triples (each mesh writes its own) and `bytes8` in the 8-bit stream before the names.
struct DtsFakeMeshes {
  int guards = 0;
  std::vector<std::int8_t> bytes8;
};

// The bytes of a node-only shape of `version` (24: what TGE writes, 26: Torque3D's details
// version; neither has a vertex format block since there are no meshes).
inline std::string WriteDtsBytes(const std::vector<DtsWriterNode>& nodes, int version = 24,
                                 const DtsFakeMeshes& meshes = DtsFakeMeshes()) {
  DtsStreams s;
  const auto n = static_cast<std::int32_t>(nodes.size());
  // counts
  s.Put32(n);  // nodes
  s.Put32(0);  // objects
  s.Put32(0);  // decals
  s.Put32(1);  // sub-shapes
  s.Put32(0);  // IFL materials
  s.Put32(0);  // node rotations
  s.Put32(0);  // node translations
  s.Put32(0);  // uniform scales
  s.Put32(0);  // aligned scales
  s.Put32(0);  // arbitrary scales
  if (version > 23) s.Put32(0);  // ground frames
  s.Put32(0);  // object states
  s.Put32(0);  // decal states
  s.Put32(0);  // triggers
  s.Put32(0);  // details
  s.Put32(0);  // meshes
  s.Put32(n);  // names: one per node
  s.Put32(0);  // smallest visible size
  s.Put32(0);  // smallest visible detail
  s.Guard();
  for (int k = 0; k < 11; ++k) s.PutF32(k < 2 ? 1.0 : 0.0);  // radius, tube radius, centre, bounds
  s.Guard();
  // Nodes with first child / next sibling links as Torque keeps them.
  std::vector<std::int32_t> first_child(nodes.size(), -1), next_sibling(nodes.size(), -1);
  for (std::int32_t i = n - 1; i >= 0; --i) {
    const int p = nodes[static_cast<size_t>(i)].parent;
    if (p >= 0) {
      next_sibling[static_cast<size_t>(i)] = first_child[static_cast<size_t>(p)];
      first_child[static_cast<size_t>(p)] = i;
    }
  }
  for (std::int32_t i = 0; i < n; ++i) {
    s.Put32(i);  // name index
    s.Put32(nodes[static_cast<size_t>(i)].parent);
    s.Put32(-1);  // first object
    s.Put32(first_child[static_cast<size_t>(i)]);
    s.Put32(next_sibling[static_cast<size_t>(i)]);
  }
  s.Guard();
  s.Guard();  // objects
  s.Guard();  // decals
  s.Guard();  // IFL materials
  s.Put32(0);  // sub-shape 0: first node, first object, first decal
  s.Put32(0);
  s.Put32(0);
  s.Guard();
  s.Put32(n);  // its node, object and decal counts
  s.Put32(0);
  s.Put32(0);
  s.Guard();
  for (const DtsWriterNode& node : nodes) {
    const Quat torque = node.local.rotation.normalized().conjugate();
    s.Put16(DtsQuat16Component(torque.x()));
    s.Put16(DtsQuat16Component(torque.y()));
    s.Put16(DtsQuat16Component(torque.z()));
    s.Put16(DtsQuat16Component(torque.w()));
  }
  for (const DtsWriterNode& node : nodes) {
    for (int k = 0; k < 3; ++k) s.PutF32(node.local.translation[k]);
  }
  s.Guard();  // default transforms (+ no keyframes)
  s.Guard();  // scales
  s.Guard();  // ground frames
  s.Guard();  // object states
  s.Guard();  // decal states
  s.Guard();  // triggers
  s.Guard();  // details
  for (int g = 0; g < meshes.guards; ++g) {
    s.Put32(1000 + g);
    s.Guard();
  }
  for (std::int8_t b : meshes.bytes8) s.Put8(b);
  s.Guard();  // meshes
  for (const DtsWriterNode& node : nodes) {
    for (char c : node.name) s.Put8(static_cast<std::int8_t>(c));
    s.Put8(0);
  }
  s.Guard();  // names

  std::string out;
  AppendU32(&out, static_cast<std::uint32_t>(version) | (124u << 16));
  const std::uint32_t size32 = static_cast<std::uint32_t>(s.s32.size());
  const std::uint32_t size16 = static_cast<std::uint32_t>((s.s16.size() + 1) / 2);
  const std::uint32_t size8 = static_cast<std::uint32_t>((s.s8.size() + 3) / 4);
  AppendU32(&out, size32 + size16 + size8);
  AppendU32(&out, size32);
  AppendU32(&out, size32 + size16);
  for (std::int32_t v : s.s32) AppendU32(&out, static_cast<std::uint32_t>(v));
  for (size_t i = 0; i < 2 * size16; ++i) {
    const auto v = static_cast<std::uint16_t>(i < s.s16.size() ? s.s16[i] : 0);
    out.push_back(static_cast<char>(v & 0xFF));
    out.push_back(static_cast<char>(v >> 8));
  }
  for (size_t i = 0; i < 4 * size8; ++i) out.push_back(static_cast<char>(i < s.s8.size() ? s.s8[i] : 0));
  AppendU32(&out, 0);  // sequences
  out.push_back(1);    // material list: binary version 1
  AppendU32(&out, 0);  // no materials
  return out;
}

// The nodes of the shape Torque makes of `rig` (its Torque names, src/torque_names.h),
// rig nodes only, with the rig's rest as default transforms: the .dts a Torque user gets
// from the same skeleton.
inline Status DtsNodesOfRig(const Rig& rig, std::vector<DtsWriterNode>* out) {
  TorqueShape shape;
  if (Status s = TorqueShapeOfRig(rig, &shape); !s) return s;
  out->clear();
  for (int i = 0; i < rig.skeleton.size(); ++i) {
    const int shape_node = shape.node_of_rig[static_cast<size_t>(i)];
    DtsWriterNode node;
    node.name = shape_node >= 0 ? shape.nodes[static_cast<size_t>(shape_node)].name : rig.skeleton.names[i];
    node.parent = rig.skeleton.parents[i];
    node.local = rig.skeleton.rest_local[i];
    out->push_back(node);
  }
  return Status::Ok();
}

}  // namespace bvhfit::testing
