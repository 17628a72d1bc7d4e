#include "src/rig_dts.h"

#include <cmath>
#include <cstdint>
#include <cstring>

#include <fmt/format.h>

#include "src/bvh.h"
#include "src/io.h"

namespace bvhfit {
namespace {

std::uint32_t LoadU32(const unsigned char* p) {
  return static_cast<std::uint32_t>(p[0]) | (static_cast<std::uint32_t>(p[1]) << 8) |
         (static_cast<std::uint32_t>(p[2]) << 16) | (static_cast<std::uint32_t>(p[3]) << 24);
}

// One of the three streams: `width` bytes per element, `count` elements from `base`.
struct DtsStream {
  const char* label;  // "32-bit", "16-bit", "8-bit"
  const unsigned char* base = nullptr;
  std::uint64_t count = 0;
  int width = 4;
  std::uint64_t pos = 0;
};

class DtsReader {
 public:
  DtsReader(const std::string& path, DtsStream s32, DtsStream s16, DtsStream s8)
      : path_(path), s32_(s32), s16_(s16), s8_(s8) {}

  // `n` elements of `stream` for `what`, or an error naming the position.
  Status Need(DtsStream& stream, std::int64_t n, const std::string& what) {
    if (n < 0 || static_cast<std::uint64_t>(n) > stream.count - stream.pos) {
      return Status::Error(fmt::format("{}: truncated or corrupt .dts: {} needs {} values of the {} stream at value {} "
                                       "of {}",
                                       path_, what, n, stream.label, stream.pos, stream.count));
    }
    return Status::Ok();
  }
  Status Get32(const std::string& what, std::int32_t* v) {
    if (Status s = Need(s32_, 1, what); !s) return s;
    *v = static_cast<std::int32_t>(LoadU32(s32_.base + 4 * s32_.pos++));
    return Status::Ok();
  }
  Status GetF32(const std::string& what, double* v) {
    std::int32_t bits = 0;
    if (Status s = Get32(what, &bits); !s) return s;
    float f = 0;
    std::memcpy(&f, &bits, sizeof f);
    *v = f;
    return Status::Ok();
  }
  Status Get16(const std::string& what, std::int16_t* v) {
    if (Status s = Need(s16_, 1, what); !s) return s;
    const unsigned char* p = s16_.base + 2 * s16_.pos++;
    *v = static_cast<std::int16_t>(static_cast<std::uint16_t>(p[0] | (p[1] << 8)));
    return Status::Ok();
  }
  Status Skip(DtsStream& stream, std::int64_t n, const std::string& what) {
    if (Status s = Need(stream, n, what); !s) return s;
    stream.pos += static_cast<std::uint64_t>(n);
    return Status::Ok();
  }
  Status Skip32(std::int64_t n, const std::string& what) { return Skip(s32_, n, what); }
  Status Skip16(std::int64_t n, const std::string& what) { return Skip(s16_, n, what); }
  // TSShapeAlloc::checkGuard: one value from each stream, each equal to the counter.
  Status Guard(const std::string& after) {
    const std::string what = fmt::format("guard {} (after the {})", guard_, after);
    std::int32_t g32 = 0;
    std::int16_t g16 = 0;
    if (Status s = Get32(what, &g32); !s) return s;
    if (Status s = Get16(what, &g16); !s) return s;
    if (Status s = Need(s8_, 1, what); !s) return s;
    const auto g8 = static_cast<std::int8_t>(s8_.base[s8_.pos++]);
    if (g32 != guard_ || g16 != static_cast<std::int16_t>(guard_) || g8 != static_cast<std::int8_t>(guard_)) {
      return Status::Error(fmt::format("{}: corrupt .dts: {}: expected {} in the 32-, 16- and 8-bit streams, found {}, "
                                       "{}, {}",
                                       path_, what, guard_, g32, g16, static_cast<int>(g8)));
    }
    ++guard_;
    return Status::Ok();
  }
  DtsStream& s8() { return s8_; }
  DtsStream& s16() { return s16_; }
  DtsStream& s32() { return s32_; }

 private:
  std::string path_;
  DtsStream s32_, s16_, s8_;
  std::int32_t guard_ = 0;
};

// A count from the header: non-negative and no larger than the stream it indexes could
// hold at `per` values each.
Status CheckCount(const std::string& path, const char* what, std::int32_t n, std::uint64_t available, int per) {
  if (n < 0 || static_cast<std::uint64_t>(n) * static_cast<std::uint64_t>(per) > available) {
    return Status::Error(fmt::format("{}: corrupt .dts: {} count {}: expected 0..{} for a file this size", path, what,
                                     n, per > 0 ? available / static_cast<std::uint64_t>(per) : available));
  }
  return Status::Ok();
}

// The names: `num_names` zero-terminated strings ending at the 8-bit stream's final guard
// (value `final_guard`, in the last dword's 0..3 padding), preceded by guard final - 1.
Status ReadNamesFromEnd(const std::string& path, const DtsStream& s8, std::int64_t num_names,
                        std::int32_t final_guard, std::vector<std::string>* names) {
  const unsigned char* b = s8.base;
  const std::int64_t size = static_cast<std::int64_t>(s8.count);
  const auto want_end = static_cast<unsigned char>(static_cast<std::int8_t>(final_guard));
  const auto want_before = static_cast<unsigned char>(static_cast<std::int8_t>(final_guard - 1));
  // The guard is the last byte written; up to 3 padding bytes follow it.
  std::int64_t end_guard = -1;
  int candidates = 0;
  for (std::int64_t p = size - 1; p >= 0 && p >= size - 4; --p) {
    if (b[p] == want_end && (num_names == 0 || (p > 0 && b[p - 1] == 0))) {
      if (end_guard < 0) end_guard = p;
      ++candidates;
    }
  }
  // Several places can only be told apart by the padding, which the writer never fills.
  if (candidates != 1) {
    return Status::Error(fmt::format("{}: corrupt .dts: expected the 8-bit stream to end with the names and guard {}; "
                                     "found {} places it could be",
                                     path, final_guard, candidates));
  }
  names->assign(static_cast<size_t>(num_names), std::string());
  std::int64_t end = end_guard;  // one past the current name's terminator
  for (std::int64_t i = num_names - 1; i >= 0; --i) {
    const std::int64_t terminator = end - 1;
    if (terminator < 0 || b[terminator] != 0) {
      return Status::Error(fmt::format("{}: corrupt .dts: name {} of {} has no terminator in the 8-bit stream", path,
                                       i, num_names));
    }
    std::int64_t start = terminator;
    while (start > 0 && b[start - 1] != 0) --start;
    if (i == 0) {
      // The first name starts after guard final - 1; a name holding that byte value makes
      // the start ambiguous, so it must be unique.
      std::int64_t found = -1;
      int count = 0;
      for (std::int64_t q = terminator - 1; q >= start - 1 && q >= 0; --q) {
        if (b[q] == want_before) {
          if (found < 0) found = q;
          ++count;
        }
      }
      if (count != 1) {
        return Status::Error(fmt::format("{}: corrupt .dts: expected guard {} just before the first name in the 8-bit "
                                         "stream; found {} places it could be",
                                         path, final_guard - 1, count));
      }
      start = found + 1;
    }
    (*names)[static_cast<size_t>(i)].assign(reinterpret_cast<const char*>(b + start),
                                            static_cast<size_t>(terminator - start));
    end = start;
  }
  return Status::Ok();
}

// After the streams: the sequences (Sequence::read with its name index, then the eight
// TSIntegerSets: S32 legacy, S32 word count <= 64, the words) and the material list's
// version byte, count and names (U8 length + bytes). Read only to refuse a file cut
// short there; their contents are not used. The per-material flag and map arrays after
// the names are not checked.
Status CheckDtsTail(std::string_view bytes, std::uint64_t pos, const std::string& path) {
  const auto* data = reinterpret_cast<const unsigned char*>(bytes.data());
  auto need = [&](std::uint64_t n, const std::string& what) {
    if (n > bytes.size() - pos) {
      return Status::Error(fmt::format("{}: truncated .dts: {} needs {} bytes at byte {}, the file has {}", path, what,
                                       n, pos, bytes.size()));
    }
    return Status::Ok();
  };
  auto get32 = [&](const std::string& what, std::int32_t* v) {
    if (Status s = need(4, what); !s) return s;
    *v = static_cast<std::int32_t>(LoadU32(data + pos));
    pos += 4;
    return Status::Ok();
  };
  std::int32_t num_sequences = 0;
  if (Status s = get32("the sequence count", &num_sequences); !s) return s;
  if (num_sequences < 0 || static_cast<std::uint64_t>(num_sequences) > bytes.size() / 60) {
    return Status::Error(fmt::format("{}: corrupt .dts: sequence count {} at byte {}", path, num_sequences, pos - 4));
  }
  for (std::int32_t q = 0; q < num_sequences; ++q) {
    const std::string what = fmt::format("sequence {}", q);
    if (Status s = need(15 * 4, what); !s) return s;  // name index, flags ... toolBegin
    pos += 15 * 4;
    for (int set = 0; set < 8; ++set) {
      std::int32_t legacy = 0, words = 0;
      if (Status s = get32(what, &legacy); !s) return s;
      if (Status s = get32(what, &words); !s) return s;
      if (words < 0 || words > 64) {
        return Status::Error(fmt::format("{}: corrupt .dts: {} has a node set of {} words; expected 0..64", path,
                                         what, words));
      }
      if (Status s = need(4ULL * static_cast<std::uint64_t>(words), what); !s) return s;
      pos += 4ULL * static_cast<std::uint64_t>(words);
    }
  }
  if (Status s = need(1, "the material list version"); !s) return s;
  ++pos;
  std::int32_t num_materials = 0;
  if (Status s = get32("the material count", &num_materials); !s) return s;
  if (num_materials < 0 || static_cast<std::uint64_t>(num_materials) > bytes.size() - pos) {
    return Status::Error(fmt::format("{}: corrupt .dts: material count {} at byte {}", path, num_materials, pos - 4));
  }
  for (std::int32_t m = 0; m < num_materials; ++m) {
    const std::string what = fmt::format("material {}'s name", m);
    if (Status s = need(1, what); !s) return s;
    const std::uint64_t length = data[pos++];
    if (Status s = need(length, what); !s) return s;
    pos += length;
  }
  return Status::Ok();
}

}  // namespace

Status ParseDtsSkeleton(std::string_view bytes, const std::string& path, DtsSkeleton* out) {
  *out = DtsSkeleton();
  const auto* data = reinterpret_cast<const unsigned char*>(bytes.data());
  if (bytes.size() < 16) {
    return Status::Error(fmt::format("{}: truncated .dts: {} bytes; expected a 16-byte header (version, buffer size, "
                                     "16-bit and 8-bit stream starts)",
                                     path, bytes.size()));
  }
  const std::uint32_t version_word = LoadU32(data);
  out->version = static_cast<int>(version_word & 0xFF);
  out->exporter_version = static_cast<int>(version_word >> 16);
  if (out->version < kDtsMinVersion || out->version > kDtsMaxVersion) {
    return Status::Error(fmt::format("{}: .dts version {}: expected {}..{} (older shapes keep skins apart, 29 and later "
                                     "encrypt the streams)",
                                     path, out->version, kDtsMinVersion, kDtsMaxVersion));
  }
  const std::uint64_t size_dwords = LoadU32(data + 4), start16 = LoadU32(data + 8), start8 = LoadU32(data + 12);
  const std::uint64_t available = (bytes.size() - 16) / 4;
  if (size_dwords > available) {
    return Status::Error(fmt::format("{}: truncated .dts: the header says {} dwords of shape data, the file holds {}",
                                     path, size_dwords, available));
  }
  if (start16 > start8 || start8 > size_dwords) {
    return Status::Error(fmt::format("{}: corrupt .dts: stream starts {} (16-bit) and {} (8-bit) of {} dwords; expected "
                                     "0 <= 16-bit start <= 8-bit start <= size",
                                     path, start16, start8, size_dwords));
  }
  if (Status t = CheckDtsTail(bytes, 16 + 4 * size_dwords, path); !t) return t;
  const unsigned char* buffer = data + 16;
  DtsStream s32{"32-bit", buffer, start16, 4};
  DtsStream s16{"16-bit", buffer + 4 * start16, 2 * (start8 - start16), 2};
  DtsStream s8{"8-bit", buffer + 4 * start8, 4 * (size_dwords - start8), 1};
  DtsReader r(path, s32, s16, s8);

  std::int32_t num_nodes = 0, num_objects = 0, num_decals = 0, num_sub_shapes = 0, num_ifl = 0;
  std::int32_t num_rots = 0, num_trans = 0, scales[3] = {0, 0, 0}, num_ground = 0;
  std::int32_t num_object_states = 0, num_decal_states = 0, num_triggers = 0, num_details = 0, num_meshes = 0;
  std::int32_t num_names = 0, unused = 0;
  Status s = r.Get32("node count", &num_nodes);
  if (s) s = r.Get32("object count", &num_objects);
  if (s) s = r.Get32("decal count", &num_decals);
  if (s) s = r.Get32("sub-shape count", &num_sub_shapes);
  if (s) s = r.Get32("IFL material count", &num_ifl);
  if (s) s = r.Get32("node rotation count", &num_rots);
  if (s) s = r.Get32("node translation count", &num_trans);
  for (int k = 0; k < 3 && s; ++k) s = r.Get32("node scale count", &scales[k]);
  if (s && out->version > 23) s = r.Get32("ground frame count", &num_ground);
  if (s) s = r.Get32("object state count", &num_object_states);
  if (s) s = r.Get32("decal state count", &num_decal_states);
  if (s) s = r.Get32("trigger count", &num_triggers);
  if (s) s = r.Get32("detail count", &num_details);
  if (s) s = r.Get32("mesh count", &num_meshes);
  if (s) s = r.Get32("name count", &num_names);
  if (s) s = r.Get32("smallest visible size", &unused);
  if (s) s = r.Get32("smallest visible detail", &unused);
  if (!s) return s;
  const std::uint64_t n32 = r.s32().count, n16 = r.s16().count, n8 = r.s8().count;
  if (Status c = CheckCount(path, "node", num_nodes, n32, 8); !c) return c;
  if (Status c = CheckCount(path, "object", num_objects, n32, 6); !c) return c;
  if (Status c = CheckCount(path, "decal", num_decals, n32, 5); !c) return c;
  if (Status c = CheckCount(path, "IFL material", num_ifl, n32, 5); !c) return c;
  if (Status c = CheckCount(path, "sub-shape", num_sub_shapes, n32, 6); !c) return c;
  if (Status c = CheckCount(path, "node rotation", num_rots, n16, 4); !c) return c;
  if (Status c = CheckCount(path, "node translation", num_trans, n32, 3); !c) return c;
  if (Status c = CheckCount(path, "name", num_names, n8, 1); !c) return c;
  if (num_nodes == 0) return Status::Error(fmt::format("{}: the .dts shape has no nodes; expected a skeleton", path));
  if (Status g = r.Guard("counts"); !g) return g;
  if (Status g = r.Skip32(11, "bounds"); !g) return g;
  if (Status g = r.Guard("bounds"); !g) return g;

  std::vector<std::int32_t> name_index(static_cast<size_t>(num_nodes)), parent(static_cast<size_t>(num_nodes));
  for (std::int32_t i = 0; i < num_nodes; ++i) {
    const std::string what = fmt::format("node {}", i);
    std::int32_t skip = 0;
    s = r.Get32(what, &name_index[static_cast<size_t>(i)]);
    if (s) s = r.Get32(what, &parent[static_cast<size_t>(i)]);
    for (int k = 0; k < 3 && s; ++k) s = r.Get32(what, &skip);  // first object, first child, next sibling
    if (!s) return s;
  }
  if (Status g = r.Guard("nodes"); !g) return g;
  if (Status g = r.Skip32(6LL * num_objects, "objects"); !g) return g;
  if (Status g = r.Guard("objects"); !g) return g;
  if (Status g = r.Skip32(5LL * num_decals, "decals"); !g) return g;
  if (Status g = r.Guard("decals"); !g) return g;
  if (Status g = r.Skip32(5LL * num_ifl, "IFL materials"); !g) return g;
  if (Status g = r.Guard("IFL materials"); !g) return g;
  if (Status g = r.Skip32(3LL * num_sub_shapes, "sub-shape starts"); !g) return g;
  if (Status g = r.Guard("sub-shape starts"); !g) return g;
  if (Status g = r.Skip32(3LL * num_sub_shapes, "sub-shape sizes"); !g) return g;
  if (Status g = r.Guard("sub-shape sizes"); !g) return g;

  out->default_local.assign(static_cast<size_t>(num_nodes), Transform::Identity());
  for (std::int32_t i = 0; i < num_nodes; ++i) {
    std::int16_t q[4] = {0, 0, 0, 0};  // x, y, z, w
    for (int k = 0; k < 4; ++k) {
      if (Status g = r.Get16(fmt::format("node {} default rotation", i), &q[k]); !g) return g;
    }
    Quat torque(q[3] / 32767.0, q[0] / 32767.0, q[1] / 32767.0, q[2] / 32767.0);
    if (torque.norm() == 0.0) torque = Quat::Identity();
    out->default_local[static_cast<size_t>(i)].rotation = torque.normalized().conjugate();
  }
  for (std::int32_t i = 0; i < num_nodes; ++i) {
    Vec3 t;
    for (int k = 0; k < 3; ++k) {
      if (Status g = r.GetF32(fmt::format("node {} default translation", i), &t[k]); !g) return g;
    }
    if (!t.allFinite()) {
      return Status::Error(fmt::format("{}: corrupt .dts: node {} default translation is not finite", path, i));
    }
    out->default_local[static_cast<size_t>(i)].translation = t;
  }
  if (Status g = r.Skip32(3LL * num_trans, "node translation keyframes"); !g) return g;
  if (Status g = r.Skip16(4LL * num_rots, "node rotation keyframes"); !g) return g;
  if (Status g = r.Guard("default transforms and keyframes"); !g) return g;

  // The final guard is the 32-bit stream's last value (assembleShape reads nothing from it
  // after the names from version 23 on).
  if (r.s32().count == 0) return Status::Error(fmt::format("{}: corrupt .dts: empty 32-bit stream", path));
  const auto final_guard = static_cast<std::int32_t>(LoadU32(r.s32().base + 4 * (r.s32().count - 1)));
  if (final_guard < 9 || r.s32().pos > r.s32().count - 1) {
    return Status::Error(fmt::format("{}: corrupt .dts: the 32-bit stream ends with {}; expected the final guard (9 or "
                                     "more) after the node data",
                                     path, final_guard));
  }
  if (Status g = ReadNamesFromEnd(path, r.s8(), num_names, final_guard, &out->names); !g) return g;
  (void)num_ground;
  (void)num_object_states;
  (void)num_decal_states;
  (void)num_triggers;
  (void)num_details;
  (void)num_meshes;
  (void)scales;

  std::vector<std::string> node_names(static_cast<size_t>(num_nodes));
  out->parents.assign(static_cast<size_t>(num_nodes), kNoParent);
  for (std::int32_t i = 0; i < num_nodes; ++i) {
    const std::int32_t n = name_index[static_cast<size_t>(i)];
    if (n < 0 || n >= num_names) {
      return Status::Error(fmt::format("{}: corrupt .dts: node {} names name {}; expected 0..{}", path, i, n,
                                       num_names - 1));
    }
    node_names[static_cast<size_t>(i)] = out->names[static_cast<size_t>(n)];
    const std::int32_t p = parent[static_cast<size_t>(i)];
    if (p < -1 || p >= i) {
      return Status::Error(fmt::format("{}: .dts node {} ('{}') has parent {}; expected -1 or a node before it "
                                       "(depth-first order)",
                                       path, i, PrintableForMessage(node_names[static_cast<size_t>(i)]), p));
    }
    out->parents[static_cast<size_t>(i)] = p < 0 ? kNoParent : p;
  }
  out->names = std::move(node_names);
  return Status::Ok();
}

Status LoadDtsRig(const std::string& path, Rig* out) {
  FileBytes bytes;
  if (Status s = ReadFileBytes(path, &bytes); !s) return s;
  DtsSkeleton dts;
  if (Status s = ParseDtsSkeleton(bytes.view(), path, &dts); !s) return s;
  Rig rig;
  rig.path = path;
  rig.format = "dts";
  rig.rest = RestSource::kNode;
  for (size_t i = 0; i < dts.names.size(); ++i) rig.skeleton.Add(dts.names[i], dts.parents[i], dts.default_local[i]);
  *out = std::move(rig);
  return Status::Ok();
}

}  // namespace bvhfit
