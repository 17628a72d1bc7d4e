#include "tools/app/output_assimp.h"

#include <cstring>

#include <fmt/format.h>

#include "src/gltf_model.h"  // LowerExtension
#include "src/io.h"

// The executable's side of .dae/.fbx output: the checks, the call into libbvhfit_assimp.so
// (tools/app/assimp/ builds the scene and runs Assimp's exporter there), the repairs of
// Assimp's binary FBX and the atomic write.
namespace bvhfit::app {
namespace {

using Mat4 = Eigen::Matrix4d;

struct AssimpFormat {
  const char* extension;
  const char* exporter;
};
constexpr AssimpFormat kFormats[] = {{".dae", "collada"}, {".fbx", "fbx"}};

const AssimpFormat* FormatOf(const std::string& path) {
  const std::string ext = LowerExtension(path);
  for (const AssimpFormat& f : kFormats) {
    if (ext == f.extension) return &f;
  }
  return nullptr;
}

// --- binary FBX null records ---------------------------------------------------------

struct FbxReader {
  const std::string& in;
  bool wide;  // version >= 7500: 64-bit offsets and counts
  size_t Header() const { return wide ? 8 : 4; }
  size_t Sentinel() const { return 3 * Header() + 1; }
  bool Read(size_t pos, uint64_t* v) const {
    if (pos + Header() > in.size()) return false;
    *v = 0;
    std::memcpy(v, in.data() + pos, Header());  // little endian, as the host
    return true;
  }
};

void PutOffset(std::string* out, size_t at, uint64_t v, bool wide) { std::memcpy(out->data() + at, &v, wide ? 8 : 4); }

// One node at `pos` appended to *out with its null record; *next gets the position after
// it in the input, *end_of_list true when `pos` holds a null record (the list ends).
Status CopyNode(const FbxReader& r, size_t pos, size_t limit, int depth, std::string* out, size_t* next,
                bool* end_of_list) {
  uint64_t end = 0, num_props = 0, prop_bytes = 0;
  *end_of_list = false;
  if (!r.Read(pos, &end) || !r.Read(pos + r.Header(), &num_props) || !r.Read(pos + 2 * r.Header(), &prop_bytes)) {
    return Status::Error(fmt::format("binary FBX: a node record at byte {} runs past the file", pos));
  }
  if (end == 0) {  // a null record already there
    *end_of_list = true;
    *next = pos + r.Sentinel();
    return Status::Ok();
  }
  const size_t name_at = pos + 3 * r.Header();
  if (name_at >= r.in.size() || end > limit || end <= pos) {
    return Status::Error(fmt::format("binary FBX: the node at byte {} ends at {}, outside its parent (..{})", pos, end,
                                     limit));
  }
  const size_t name_len = static_cast<unsigned char>(r.in[name_at]);
  const size_t props_at = name_at + 1 + name_len;
  if (props_at > end || prop_bytes > end - props_at) {
    return Status::Error(fmt::format("binary FBX: the node at byte {} has properties past its end", pos));
  }
  if (depth > 64) return Status::Error(fmt::format("binary FBX: nodes nested deeper than 64 at byte {}", pos));
  const size_t start = out->size();
  out->append(r.in, pos, props_at + prop_bytes - pos);  // header (offsets fixed below), name, properties
  size_t child = props_at + prop_bytes;
  const bool has_children = child < end;
  while (child < end) {
    bool last = false;
    size_t after = 0;
    if (Status s = CopyNode(r, child, end, depth + 1, out, &after, &last); !s) return s;
    child = after;
    if (last) break;
  }
  if (child != end) return Status::Error(fmt::format("binary FBX: the node at byte {} does not end at {}", pos, end));
  // Nodes the writer always gives a (possibly empty) scope; readers refuse them without.
  const std::string name = r.in.substr(name_at + 1, name_len);
  if (has_children || name == "References" || name == "AnimationLayer") out->append(r.Sentinel(), '\0');
  PutOffset(out, start, out->size(), r.wide);
  *next = end;
  return Status::Ok();
}

// --- binary FBX key times ------------------------------------------------------------

constexpr int64_t kFbxTicksPerSecond = 46186158000;  // FBX KTime units

// Walks the properties at [at, end) of one node; `visit(type, offset_of_payload, count)`
// sees each (count: array length, 1 for scalars, string length for S/R). False when they
// run past `end`.
template <typename Visit>
bool ForEachProperty(const std::string& in, size_t at, size_t end, uint64_t count, Visit visit) {
  for (uint64_t k = 0; k < count; ++k) {
    if (at >= end) return false;
    const char type = in[at++];
    auto u32 = [&](size_t pos) {
      uint32_t v = 0;
      std::memcpy(&v, in.data() + pos, 4);
      return v;
    };
    size_t size = 0;
    switch (type) {
      case 'Y': size = 2; break;
      case 'C': size = 1; break;
      case 'I': case 'F': size = 4; break;
      case 'D': case 'L': size = 8; break;
      case 'f': case 'd': case 'l': case 'i': case 'b': {
        if (at + 12 > end) return false;
        const uint32_t n = u32(at), encoding = u32(at + 4), bytes = u32(at + 8);
        if (at + 12 + bytes > end) return false;
        visit(type, encoding == 0 ? at + 12 : std::string::npos, n);
        at += 12 + bytes;
        continue;
      }
      case 'S': case 'R': {
        if (at + 4 > end) return false;
        const uint32_t n = u32(at);
        if (at + 4 + n > end) return false;
        visit(type, at + 4, n);
        at += 4 + n;
        continue;
      }
      default: return false;
    }
    if (at + size > end) return false;
    visit(type, at, 1);
    at += size;
  }
  return true;
}

// Assimp 5.2's FBX writer truncates every key time to whole seconds (assimp issues 4556,
// 5711). The motion has one key per frame on every curve, so each KeyTime array is
// rewritten as frame * frame_time, and the stack's LocalStop/ReferenceStop as the clip's
// length. `fbx` is a well-formed binary FBX (after RepairFbxNullRecords).
void FixFbxKeyTimes(std::string* fbx, double frame_time_s, std::int64_t num_frames) {
  uint32_t version = 0;
  std::memcpy(&version, fbx->data() + 23, 4);
  const FbxReader r{*fbx, version >= 7500};
  const int64_t stop = static_cast<int64_t>(std::llround((num_frames - 1) * frame_time_s * kFbxTicksPerSecond));
  std::vector<std::pair<size_t, size_t>> stack = {{27, fbx->size()}};  // node lists to walk: [begin, end)
  while (!stack.empty()) {
    auto [pos, limit] = stack.back();
    stack.pop_back();
    while (pos + r.Sentinel() <= limit) {
      uint64_t end = 0, num_props = 0, prop_bytes = 0;
      if (!r.Read(pos, &end) || end == 0 || end <= pos || end > limit) break;
      r.Read(pos + r.Header(), &num_props);
      r.Read(pos + 2 * r.Header(), &prop_bytes);
      const size_t name_at = pos + 3 * r.Header();
      const size_t name_len = static_cast<unsigned char>((*fbx)[name_at]);
      const std::string name = fbx->substr(name_at + 1, name_len);
      const size_t props_at = name_at + 1 + name_len, props_end = props_at + prop_bytes;
      if (props_end > end) break;
      if (name == "KeyTime") {
        ForEachProperty(*fbx, props_at, props_end, num_props, [&](char type, size_t at, uint32_t n) {
          if (type != 'l' || at == std::string::npos || n != static_cast<uint64_t>(num_frames)) return;
          for (uint32_t f = 0; f < n; ++f) {
            const int64_t t = static_cast<int64_t>(std::llround(f * frame_time_s * kFbxTicksPerSecond));
            std::memcpy(fbx->data() + at + 8 * f, &t, 8);
          }
        });
      } else if (name == "P") {
        std::string key;
        ForEachProperty(*fbx, props_at, props_end, num_props, [&](char type, size_t at, uint32_t n) {
          if (type == 'S' && key.empty()) key = fbx->substr(at, n);
          if (type == 'L' && (key == "LocalStop" || key == "ReferenceStop")) std::memcpy(fbx->data() + at, &stop, 8);
        });
      }
      if (props_end < end) stack.emplace_back(props_end, end);
      pos = end;
    }
  }
}

// Assimp output is a copy of the target's own scene, so only an Assimp-read rig has one,
// and the motion must be one frame after another of the rig's joints.
Status CheckAssimpMotionInput(const std::string& out_path, const AssimpFormat* format, const Rig& rig,
                              const TargetMotion& motion) {
  if (format == nullptr) return Status::Error(fmt::format("{}: not a format written through Assimp", out_path));
  if (rig.format != "assimp") {
    return Status::Error(fmt::format("{}: {} output writes the animation into a copy of the target's scene, but {} is "
                                     "a {} rig; write .bvh{} instead", out_path, format->extension, rig.path, rig.format,
                                     rig.format == "gltf" ? ", .gltf or .glb" : ""));
  }
  if (motion.num_nodes != rig.skeleton.size() || motion.num_frames < 1 || !(motion.frame_time_s > 0) ||
      motion.local.size() != static_cast<size_t>(motion.num_nodes) * static_cast<size_t>(motion.num_frames)) {
    return Status::Error(fmt::format("{}: the motion does not fit the rig {}", out_path, rig.path));
  }
  return Status::Ok();
}

}  // namespace

Status RepairFbxNullRecords(const std::string& fbx, std::string* out) {
  constexpr size_t kHeader = 27;  // "Kaydara FBX Binary  \0\x1a\0" + uint32 version
  if (fbx.size() < kHeader || fbx.compare(0, 18, "Kaydara FBX Binary") != 0) {
    return Status::Error("binary FBX: the Kaydara header is missing");
  }
  uint32_t version = 0;
  std::memcpy(&version, fbx.data() + 23, 4);
  const FbxReader r{fbx, version >= 7500};
  out->assign(fbx, 0, kHeader);
  size_t pos = kHeader;
  static const char kFooterId[] = "\xfa\xbc\xab\x09\xd0\xc8\xd4\x66";  // FBX's footer starts so
  while (true) {
    uint64_t end = 0;
    // The top level ends at a null record, or where the footer starts.
    if (!r.Read(pos, &end)) return Status::Error(fmt::format("binary FBX: the file ends inside a node at byte {}", pos));
    if (end == 0 || fbx.compare(pos, 8, kFooterId, 8) == 0) break;
    bool last = false;
    size_t next = 0;
    if (Status s = CopyNode(r, pos, fbx.size(), 0, out, &next, &last); !s) return s;
    pos = next;
  }
  uint64_t end = 1;
  if (r.Read(pos, &end) && end == 0) pos += r.Sentinel();  // the writer's own null record, if any
  out->append(r.Sentinel(), '\0');
  out->append(fbx, pos, std::string::npos);  // the footer
  return Status::Ok();
}

bool IsAssimpOutputPath(const std::string& path) { return FormatOf(path) != nullptr; }

Status WriteAssimpMotion(const std::string& out_path, const Rig& rig, const TargetMotion& motion,
                         const std::string& animation_name) {
  const AssimpFormat* format = FormatOf(out_path);
  if (Status st = CheckAssimpMotionInput(out_path, format, rig, motion); !st) return st;
  const void* table = nullptr;
  if (Status st = LoadModuleTable(kAssimpModuleFile, kAssimpOutputFactory, sizeof(AssimpOutputModule),
                                  out_path + ": writing through Assimp", &table);
      !st) {
    return st;
  }
  std::string bytes;
  if (Status st = static_cast<const AssimpOutputModule*>(table)->export_motion(out_path, format->exporter, rig, motion,
                                                                               animation_name, &bytes);
      !st) {
    return st;
  }
  // A binary FBX gets the null records and key times Assimp's writer gets wrong repaired.
  if (std::string(format->exporter) == "fbx") {
    std::string repaired;
    if (Status st = RepairFbxNullRecords(bytes, &repaired); !st) {
      return Status::Error(fmt::format("{}: {} (from Assimp's exporter)", out_path, st.message()));
    }
    bytes = std::move(repaired);
    FixFbxKeyTimes(&bytes, motion.frame_time_s, motion.num_frames);
  }
  return WriteFileAtomic(out_path, bytes);
}

}  // namespace bvhfit::app
