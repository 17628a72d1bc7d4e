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

// The 16-byte file header as written, before any of it is checked.
struct DtsHeader {
  int version = 0;
  int exporter_version = 0;
  std::uint64_t size_dwords = 0;  // the three streams together
  std::uint64_t start16 = 0;      // where the 16-bit stream starts, in dwords
  std::uint64_t start8 = 0;       // where the 8-bit stream starts, in dwords
};

Status ReadDtsHeader(std::string_view bytes, const std::string& path, DtsHeader* header) {
  const auto* data = reinterpret_cast<const unsigned char*>(bytes.data());
  if (bytes.size() < 16) {
    return Status::Error(fmt::format("{}: truncated .dts: {} bytes; expected a 16-byte header (version, buffer size, "
                                     "16-bit and 8-bit stream starts)",
                                     path, bytes.size()));
  }
  const std::uint32_t version_word = LoadU32(data);
  header->version = static_cast<int>(version_word & 0xFF);
  header->exporter_version = static_cast<int>(version_word >> 16);
  header->size_dwords = LoadU32(data + 4);
  header->start16 = LoadU32(data + 8);
  header->start8 = LoadU32(data + 12);
  return Status::Ok();
}

// A version this reader knows the layout of, and streams that fit the file in order.
Status CheckDtsHeader(const DtsHeader& header, std::uint64_t file_bytes, const std::string& path) {
  if (header.version < kDtsMinVersion || header.version > kDtsMaxVersion) {
    return Status::Error(fmt::format("{}: .dts version {}: expected {}..{} (older shapes keep skins apart, 29 and later "
                                     "encrypt the streams)",
                                     path, header.version, kDtsMinVersion, kDtsMaxVersion));
  }
  const std::uint64_t available = (file_bytes - 16) / 4;
  if (header.size_dwords > available) {
    return Status::Error(fmt::format("{}: truncated .dts: the header says {} dwords of shape data, the file holds {}",
                                     path, header.size_dwords, available));
  }
  if (header.start16 > header.start8 || header.start8 > header.size_dwords) {
    return Status::Error(fmt::format("{}: corrupt .dts: stream starts {} (16-bit) and {} (8-bit) of {} dwords; expected "
                                     "0 <= 16-bit start <= 8-bit start <= size",
                                     path, header.start16, header.start8, header.size_dwords));
  }
  return Status::Ok();
}

DtsReader MakeDtsReader(std::string_view bytes, const DtsHeader& header, const std::string& path) {
  const unsigned char* buffer = reinterpret_cast<const unsigned char*>(bytes.data()) + 16;
  DtsStream s32{"32-bit", buffer, header.start16, 4};
  DtsStream s16{"16-bit", buffer + 4 * header.start16, 2 * (header.start8 - header.start16), 2};
  DtsStream s8{"8-bit", buffer + 4 * header.start8, 4 * (header.size_dwords - header.start8), 1};
  return DtsReader(path, s32, s16, s8);
}

// The counts at the start of the 32-bit stream that the skeleton reads or skips over; the
// others are read only to step past them.
struct DtsCounts {
  std::int32_t nodes = 0, objects = 0, decals = 0, sub_shapes = 0, ifl = 0;
  std::int32_t rotations = 0, translations = 0, names = 0;
};

Status ReadDtsCounts(DtsReader& r, int version, DtsCounts* c) {
  std::int32_t unused = 0;
  Status s = r.Get32("node count", &c->nodes);
  if (s) s = r.Get32("object count", &c->objects);
  if (s) s = r.Get32("decal count", &c->decals);
  if (s) s = r.Get32("sub-shape count", &c->sub_shapes);
  if (s) s = r.Get32("IFL material count", &c->ifl);
  if (s) s = r.Get32("node rotation count", &c->rotations);
  if (s) s = r.Get32("node translation count", &c->translations);
  for (int k = 0; k < 3 && s; ++k) s = r.Get32("node scale count", &unused);
  if (s && version > 23) s = r.Get32("ground frame count", &unused);
  if (s) s = r.Get32("object state count", &unused);
  if (s) s = r.Get32("decal state count", &unused);
  if (s) s = r.Get32("trigger count", &unused);
  if (s) s = r.Get32("detail count", &unused);
  if (s) s = r.Get32("mesh count", &unused);
  if (s) s = r.Get32("name count", &c->names);
  if (s) s = r.Get32("smallest visible size", &unused);
  if (s) s = r.Get32("smallest visible detail", &unused);
  return s;
}

// Counts no larger than their streams can hold, so that nothing is allocated for a
// corrupt file's huge count; and at least one node, or there is no skeleton.
Status CheckDtsCounts(const DtsCounts& c, DtsReader& r, const std::string& path) {
  const std::uint64_t n32 = r.s32().count, n16 = r.s16().count, n8 = r.s8().count;
  if (Status s = CheckCount(path, "node", c.nodes, n32, 8); !s) return s;
  if (Status s = CheckCount(path, "object", c.objects, n32, 6); !s) return s;
  if (Status s = CheckCount(path, "decal", c.decals, n32, 5); !s) return s;
  if (Status s = CheckCount(path, "IFL material", c.ifl, n32, 5); !s) return s;
  if (Status s = CheckCount(path, "sub-shape", c.sub_shapes, n32, 6); !s) return s;
  if (Status s = CheckCount(path, "node rotation", c.rotations, n16, 4); !s) return s;
  if (Status s = CheckCount(path, "node translation", c.translations, n32, 3); !s) return s;
  if (Status s = CheckCount(path, "name", c.names, n8, 1); !s) return s;
  if (c.nodes == 0) return Status::Error(fmt::format("{}: the .dts shape has no nodes; expected a skeleton", path));
  return Status::Ok();
}

// Per node, the name index and parent index as the file gives them (checked once the
// names are known, so that a message can name the node).
struct DtsNodeRecords {
  std::vector<std::int32_t> name_index;
  std::vector<std::int32_t> parent;
};

Status ReadDtsNodeRecords(DtsReader& r, std::int32_t num_nodes, DtsNodeRecords* nodes) {
  nodes->name_index.assign(static_cast<size_t>(num_nodes), 0);
  nodes->parent.assign(static_cast<size_t>(num_nodes), 0);
  for (std::int32_t i = 0; i < num_nodes; ++i) {
    const std::string what = fmt::format("node {}", i);
    std::int32_t skip = 0;
    Status s = r.Get32(what, &nodes->name_index[static_cast<size_t>(i)]);
    if (s) s = r.Get32(what, &nodes->parent[static_cast<size_t>(i)]);
    for (int k = 0; k < 3 && s; ++k) s = r.Get32(what, &skip);  // first object, first child, next sibling
    if (!s) return s;
  }
  return r.Guard("nodes");
}

// The tables between the nodes and the default transforms, each closed by its guard.
Status SkipDtsShapeTables(DtsReader& r, const DtsCounts& c) {
  if (Status s = r.Skip32(6LL * c.objects, "objects"); !s) return s;
  if (Status s = r.Guard("objects"); !s) return s;
  if (Status s = r.Skip32(5LL * c.decals, "decals"); !s) return s;
  if (Status s = r.Guard("decals"); !s) return s;
  if (Status s = r.Skip32(5LL * c.ifl, "IFL materials"); !s) return s;
  if (Status s = r.Guard("IFL materials"); !s) return s;
  if (Status s = r.Skip32(3LL * c.sub_shapes, "sub-shape starts"); !s) return s;
  if (Status s = r.Guard("sub-shape starts"); !s) return s;
  if (Status s = r.Skip32(3LL * c.sub_shapes, "sub-shape sizes"); !s) return s;
  return r.Guard("sub-shape sizes");
}

// The default rotations (16-bit stream) and translations (32-bit stream) as
// parent_from_node, then past the keyframes to their guard.
Status ReadDtsDefaultTransforms(DtsReader& r, const DtsCounts& c, const std::string& path,
                                std::vector<Transform>* default_local) {
  default_local->assign(static_cast<size_t>(c.nodes), Transform::Identity());
  for (std::int32_t i = 0; i < c.nodes; ++i) {
    std::int16_t q[4] = {0, 0, 0, 0};  // x, y, z, w
    for (int k = 0; k < 4; ++k) {
      if (Status s = r.Get16(fmt::format("node {} default rotation", i), &q[k]); !s) return s;
    }
    Quat torque(q[3] / 32767.0, q[0] / 32767.0, q[1] / 32767.0, q[2] / 32767.0);
    if (torque.norm() == 0.0) torque = Quat::Identity();
    (*default_local)[static_cast<size_t>(i)].rotation = torque.normalized().conjugate();
  }
  for (std::int32_t i = 0; i < c.nodes; ++i) {
    Vec3 t;
    for (int k = 0; k < 3; ++k) {
      if (Status s = r.GetF32(fmt::format("node {} default translation", i), &t[k]); !s) return s;
    }
    if (!t.allFinite()) {
      return Status::Error(fmt::format("{}: corrupt .dts: node {} default translation is not finite", path, i));
    }
    (*default_local)[static_cast<size_t>(i)].translation = t;
  }
  if (Status s = r.Skip32(3LL * c.translations, "node translation keyframes"); !s) return s;
  if (Status s = r.Skip16(4LL * c.rotations, "node rotation keyframes"); !s) return s;
  return r.Guard("default transforms and keyframes");
}

// The final guard is the 32-bit stream's last value (assembleShape reads nothing from it
// after the names from version 23 on), and it must lie past what was read.
Status ReadDtsFinalGuard(const DtsStream& s32, const std::string& path, std::int32_t* final_guard) {
  if (s32.count == 0) return Status::Error(fmt::format("{}: corrupt .dts: empty 32-bit stream", path));
  *final_guard = static_cast<std::int32_t>(LoadU32(s32.base + 4 * (s32.count - 1)));
  if (*final_guard < 9 || s32.pos > s32.count - 1) {
    return Status::Error(fmt::format("{}: corrupt .dts: the 32-bit stream ends with {}; expected the final guard (9 or "
                                     "more) after the node data",
                                     path, *final_guard));
  }
  return Status::Ok();
}

// Replaces `out->names` (the shape's name table) by each node's name and fills
// `out->parents`, refusing a name index out of the table or a parent not before its node.
Status NameDtsNodes(const DtsNodeRecords& nodes, std::int32_t num_names, const std::string& path, DtsSkeleton* out) {
  const auto num_nodes = static_cast<std::int32_t>(nodes.name_index.size());
  std::vector<std::string> node_names(static_cast<size_t>(num_nodes));
  out->parents.assign(static_cast<size_t>(num_nodes), kNoParent);
  for (std::int32_t i = 0; i < num_nodes; ++i) {
    const std::int32_t n = nodes.name_index[static_cast<size_t>(i)];
    if (n < 0 || n >= num_names) {
      return Status::Error(fmt::format("{}: corrupt .dts: node {} names name {}; expected 0..{}", path, i, n,
                                       num_names - 1));
    }
    node_names[static_cast<size_t>(i)] = out->names[static_cast<size_t>(n)];
    const std::int32_t p = nodes.parent[static_cast<size_t>(i)];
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

}  // namespace

// The steps follow assembleShape's order of reading; the tail after the streams is
// checked first so that a file cut short there is refused before anything is parsed.
Status ParseDtsSkeleton(std::string_view bytes, const std::string& path, DtsSkeleton* out) {
  *out = DtsSkeleton();
  DtsHeader header;
  if (Status s = ReadDtsHeader(bytes, path, &header); !s) return s;
  out->version = header.version;
  out->exporter_version = header.exporter_version;
  if (Status s = CheckDtsHeader(header, bytes.size(), path); !s) return s;
  if (Status s = CheckDtsTail(bytes, 16 + 4 * header.size_dwords, path); !s) return s;
  DtsReader r = MakeDtsReader(bytes, header, path);

  DtsCounts counts;
  if (Status s = ReadDtsCounts(r, header.version, &counts); !s) return s;
  if (Status s = CheckDtsCounts(counts, r, path); !s) return s;
  if (Status s = r.Guard("counts"); !s) return s;
  if (Status s = r.Skip32(11, "bounds"); !s) return s;
  if (Status s = r.Guard("bounds"); !s) return s;
  DtsNodeRecords nodes;
  if (Status s = ReadDtsNodeRecords(r, counts.nodes, &nodes); !s) return s;
  if (Status s = SkipDtsShapeTables(r, counts); !s) return s;
  if (Status s = ReadDtsDefaultTransforms(r, counts, path, &out->default_local); !s) return s;
  std::int32_t final_guard = 0;
  if (Status s = ReadDtsFinalGuard(r.s32(), path, &final_guard); !s) return s;
  if (Status s = ReadNamesFromEnd(path, r.s8(), counts.names, final_guard, &out->names); !s) return s;
  return NameDtsNodes(nodes, counts.names, path, out);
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
