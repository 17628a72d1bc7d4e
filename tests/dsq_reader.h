// A DSQ reader for the tests, written from Torque3D's importSequences / Sequence::read /
// TSIntegerSet::read (ts/tsShapeOldRead.cpp, tsIntegerSet.cpp), field by field and
// independent of cfg/dsq.cpp. Rotations decode through Torque's own quaternion-to-matrix
// (m_quatF_set_matF_C, math/mMath_C.cpp), written out below.
#pragma once

#include <array>
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include "src/conventions.h"

namespace bvhfit::testing {

struct DsqIntegerSet {
  std::int32_t legacy = -1;
  std::vector<std::uint32_t> words;
  bool Test(int i) const {
    const std::size_t w = static_cast<std::size_t>(i) / 32;
    return w < words.size() && ((words[w] >> (i % 32)) & 1u) != 0;
  }
  int Count() const {
    int c = 0;
    for (std::uint32_t w : words)
      for (int b = 0; b < 32; ++b) c += (w >> b) & 1u;
    return c;
  }
};

struct DsqFile {
  std::int32_t version = 0;
  std::vector<std::string> node_names;
  std::int32_t legacy_objects = -1, shape_objects = -1;
  std::vector<std::array<std::int16_t, 4>> rotations;  // x, y, z, w as stored
  std::vector<std::array<float, 3>> translations;
  std::int32_t uniform_scales = -1, aligned_scales = -1, arbitrary_scales = -1, ground_frames = -1;
  std::int32_t object_states = -1, num_sequences = -1;
  std::string sequence_name;
  std::uint32_t flags = 0;
  std::int32_t num_keyframes = 0;
  float duration = 0;
  std::int32_t priority = 0, first_ground_frame = -1, num_ground_frames = -1, base_rotation = -1,
               base_translation = -1, base_scale = -1, base_object_state = -1, base_decal_state = -1,
               first_trigger = -1, num_triggers = -1;
  float tool_begin = -1;
  DsqIntegerSet rotation_matters, translation_matters, scale_matters, decals, ifls, vis_matters, frame_matters,
      mat_frame_matters;
  std::int32_t num_triggers_at_end = -1;
};

// Little-endian reader that fails the test (and stops) on a short file.
class DsqByteReader {
 public:
  explicit DsqByteReader(const std::string& bytes) : bytes_(bytes) {}
  bool ok() const { return ok_; }
  std::size_t remaining() const { return bytes_.size() - pos_; }
  std::uint32_t U32() {
    if (!Need(4)) return 0;
    std::uint32_t v = 0;
    for (int i = 3; i >= 0; --i) v = (v << 8) | static_cast<unsigned char>(bytes_[pos_ + i]);
    pos_ += 4;
    return v;
  }
  std::int32_t S32() { return static_cast<std::int32_t>(U32()); }
  std::int16_t S16() {
    if (!Need(2)) return 0;
    const auto lo = static_cast<unsigned char>(bytes_[pos_]);
    const auto hi = static_cast<unsigned char>(bytes_[pos_ + 1]);
    pos_ += 2;
    return static_cast<std::int16_t>(static_cast<std::uint16_t>(lo | (hi << 8)));
  }
  float F32() {
    const std::uint32_t bits = U32();
    float f;
    std::memcpy(&f, &bits, 4);
    return f;
  }
  std::string Name() {
    const std::int32_t n = S32();
    if (n < 0 || !Need(static_cast<std::size_t>(n))) return {};
    std::string s = bytes_.substr(pos_, static_cast<std::size_t>(n));
    pos_ += static_cast<std::size_t>(n);
    return s;
  }
  DsqIntegerSet Set() {
    DsqIntegerSet set;
    set.legacy = S32();
    const std::int32_t n = S32();
    if (n < 0 || n > 64) {
      ok_ = false;
      return set;
    }
    for (int i = 0; i < n; ++i) set.words.push_back(U32());
    return set;
  }

 private:
  bool Need(std::size_t n) {
    if (!ok_ || bytes_.size() - pos_ < n) ok_ = false;
    return ok_;
  }
  const std::string& bytes_;
  std::size_t pos_ = 0;
  bool ok_ = true;
};

// The field order of importSequences for a version > 21 file.
inline bool ReadDsq(const std::string& bytes, DsqFile* d) {
  DsqByteReader r(bytes);
  d->version = r.S32();
  const std::int32_t num_nodes = r.S32();
  if (num_nodes < 0 || num_nodes > 100000) return false;
  for (int i = 0; i < num_nodes && r.ok(); ++i) d->node_names.push_back(r.Name());
  d->legacy_objects = r.S32();
  d->shape_objects = r.S32();
  const std::int32_t num_rot = r.S32();
  for (int i = 0; i < num_rot && r.ok(); ++i) {
    std::array<std::int16_t, 4> q;
    for (auto& c : q) c = r.S16();
    d->rotations.push_back(q);
  }
  const std::int32_t num_trans = r.S32();
  for (int i = 0; i < num_trans && r.ok(); ++i) {
    std::array<float, 3> t;
    for (auto& c : t) c = r.F32();
    d->translations.push_back(t);
  }
  d->uniform_scales = r.S32();
  d->aligned_scales = r.S32();
  d->arbitrary_scales = r.S32();
  d->ground_frames = r.S32();
  d->object_states = r.S32();
  d->num_sequences = r.S32();
  d->sequence_name = r.Name();
  d->flags = r.U32();
  d->num_keyframes = r.S32();
  d->duration = r.F32();
  d->priority = r.S32();
  d->first_ground_frame = r.S32();
  d->num_ground_frames = r.S32();
  d->base_rotation = r.S32();
  d->base_translation = r.S32();
  d->base_scale = r.S32();
  d->base_object_state = r.S32();
  d->base_decal_state = r.S32();
  d->first_trigger = r.S32();
  d->num_triggers = r.S32();
  d->tool_begin = r.F32();
  d->rotation_matters = r.Set();
  d->translation_matters = r.Set();
  d->scale_matters = r.Set();
  d->decals = r.Set();
  d->ifls = r.Set();
  d->vis_matters = r.Set();
  d->frame_matters = r.Set();
  d->mat_frame_matters = r.Set();
  d->num_triggers_at_end = r.S32();
  return r.ok() && r.remaining() == 0;
}

// Torque's m_quatF_set_matF_C, entry by entry (m[r][c] of a MatrixF, which maps column
// vectors: its translation sits in column 3). Note m[0][1] = xy + wz: the transpose of the
// textbook matrix.
inline Mat3 TorqueQuatToMatrix(const std::array<std::int16_t, 4>& q16) {
  const double x = q16[0] / 32767.0, y = q16[1] / 32767.0, z = q16[2] / 32767.0, w = q16[3] / 32767.0;
  const double xs = x * 2, ys = y * 2, zs = z * 2;
  const double wx = w * xs, wy = w * ys, wz = w * zs;
  const double xx = x * xs, xy = x * ys, xz = x * zs, yy = y * ys, yz = y * zs, zz = z * zs;
  Mat3 m;
  m(0, 0) = 1 - (yy + zz);
  m(1, 0) = xy - wz;
  m(2, 0) = xz + wy;
  m(0, 1) = xy + wz;
  m(1, 1) = 1 - (xx + zz);
  m(2, 1) = yz - wx;
  m(0, 2) = xz - wy;
  m(1, 2) = yz + wx;
  m(2, 2) = 1 - (xx + yy);
  return m;
}

}  // namespace bvhfit::testing
