#include "src/gltf_model.h"

#include <sys/stat.h>

#include <algorithm>
#include <atomic>
#include <cctype>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <cstdint>
#include <limits>
#include <map>
#include <mutex>
#include <sstream>
#include <string_view>
#include <utility>

#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <tiny_gltf.h>

#include "src/bvh.h"  // PrintableForMessage
#include "src/gltf_check.h"
#include "src/io.h"
#include "src/quat_io.h"

namespace bvhfit {
namespace {

// Never decodes: bvhfit does not look at pixels. Only an image embedded as a data: uri
// keeps its encoded bytes (they exist nowhere else, and SaveGltfModel writes them back
// as they were); an image in a bufferView stays there, and an external image file is
// never read (its uri is kept as written).
bool KeepEmbeddedImageBytes(tinygltf::Image* image, const int, std::string*, std::string*, int, int,
                            const unsigned char* bytes, int size, void*) {
  if (image->bufferView < 0 && image->uri.empty() && bytes && size > 0) {
    image->image.assign(bytes, bytes + size);
    image->as_is = true;
  }
  return true;
}

std::string Base64(const std::vector<unsigned char>& data) {
  static const char* kAlphabet = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((data.size() + 2) / 3 * 4);
  size_t i = 0;
  for (; i + 2 < data.size(); i += 3) {
    const unsigned v = (data[i] << 16) | (data[i + 1] << 8) | data[i + 2];
    out += kAlphabet[(v >> 18) & 63];
    out += kAlphabet[(v >> 12) & 63];
    out += kAlphabet[(v >> 6) & 63];
    out += kAlphabet[v & 63];
  }
  if (i + 1 == data.size()) {
    const unsigned v = data[i] << 16;
    out += kAlphabet[(v >> 18) & 63];
    out += kAlphabet[(v >> 12) & 63];
    out += "==";
  } else if (i + 2 == data.size()) {
    const unsigned v = (data[i] << 16) | (data[i + 1] << 8);
    out += kAlphabet[(v >> 18) & 63];
    out += kAlphabet[(v >> 12) & 63];
    out += kAlphabet[(v >> 6) & 63];
    out += '=';
  }
  return out;
}

// Images that came from a data: uri are written back as a data uri of their original
// bytes. External images (never read, so without bytes) keep their uri as written;
// images in a bufferView are not passed here by tinygltf (they stay in their bufferView).
bool EmbedImageBytes(const std::string*, const std::string* filename, const tinygltf::Image* image, bool,
                     std::string* out_uri, void*) {
  if (!image->as_is || image->image.empty()) return false;  // keep the original uri
  std::string mime = image->mimeType;
  if (mime.empty()) {
    const std::string ext = LowerExtension(*filename);
    mime = ext == ".png" ? "image/png" : (ext == ".jpg" || ext == ".jpeg") ? "image/jpeg" : "application/octet-stream";
  }
  *out_uri = "data:" + mime + ";base64," + Base64(image->image);
  return true;
}

// tinygltf's file access, limited to the buffer files the checks let through: it asks
// for `folder/<its decoding of the uri>` and gets the file that the check resolved
// (links followed, inside the rig's folder). Images are never read (their uris are
// kept as written), nothing is written, and no path is shell-expanded (tinygltf's
// default ExpandFilePath runs wordexp).
struct RigFiles {
  std::map<std::string, std::string> buffer_files;  // tinygltf's path -> resolved path
};

bool RigFileExists(const std::string& path, void* user) {
  return static_cast<const RigFiles*>(user)->buffer_files.count(path) > 0;
}
std::string KeepPath(const std::string& path, void*) { return path; }
bool ReadRigFile(std::vector<unsigned char>* out, std::string* err, const std::string& path, void* user) {
  const auto& files = static_cast<const RigFiles*>(user)->buffer_files;
  const auto it = files.find(path);
  if (it == files.end()) {
    if (err) *err = "not a buffer file of this rig";
    return false;
  }
  std::string bytes;
  if (Status s = ReadFileToString(it->second, &bytes); !s) {
    if (err) *err = s.message();
    return false;
  }
  out->assign(bytes.begin(), bytes.end());
  return true;
}
bool RefuseWrite(std::string* err, const std::string&, const std::vector<unsigned char>&, void*) {
  if (err) *err = "bvhfit does not let tinygltf write files";
  return false;
}

std::string FolderOf(const std::string& path) {
  const size_t slash = path.find_last_of('/');
  if (slash == std::string::npos) return ".";
  return slash == 0 ? "/" : path.substr(0, slash);
}

// tinygltf's JoinPath, so that the keys match the paths it asks for.
std::string JoinLikeTinygltf(const std::string& folder, const std::string& name) {
  if (folder.empty()) return name;
  return folder.back() == '/' ? folder + name : folder + "/" + name;
}

// Every external uri resolved: buffers must be regular files inside the folder; images
// must not lead outside (they are never read). Messages quote only the uri, never what
// lies outside the folder (whether it exists, its size).
Status ResolveExternalFiles(const std::string& path, const std::string& folder, const GltfJsonFacts& facts,
                            RigFiles* files, std::vector<std::string>* external_files) {
  for (const GltfExternalUri& u : facts.external) {
    const std::string where = fmt::format("{}: {}s[{}].uri '{}'", path, u.kind, u.index, PrintableForMessage(u.uri, 80));
    std::string real;
    const UriPlace place = ResolveInFolder(folder, u.relative_path, &real);
    if (place == UriPlace::kOutside) {
      return Status::Error(where + " goes through a link that does not stay in the rig's folder; refused (only files "
                                   "in the rig's folder are read)");
    }
    if (place == UriPlace::kInside && external_files) external_files->push_back(real);
    if (std::string(u.kind) == "image") continue;
    if (place == UriPlace::kMissing) return Status::Error(where + ": no such file in the rig's folder");
    struct stat st {};
    if (::stat(real.c_str(), &st) != 0 || !S_ISREG(st.st_mode)) {
      return Status::Error(where + ": not a regular file; expected the buffer's bytes");
    }
    const std::string key = JoinLikeTinygltf(folder, u.tinygltf_decoded);
    const auto [it, added] = files->buffer_files.emplace(key, real);
    if (!added && it->second != real) {
      return Status::Error(where + ": tinygltf would read it as the same file as another buffer's uri; rename one");
    }
  }
  return Status::Ok();
}

// A GLB whose BIN chunk is longer than its buffer's declared byteLength, with views in
// that tail (published VRM files): tinygltf copied only byteLength bytes; take the chunk.
void ReadChunkTails(const GlbChunks& glb, const GltfJsonFacts& facts, tinygltf::Model* model) {
  for (int b : facts.buffers_reading_chunk_tail) {
    if (b >= 0 && b < static_cast<int>(model->buffers.size())) {
      model->buffers[b].data.assign(glb.bin.begin(), glb.bin.end());
    }
  }
}

}  // namespace

std::string LowerExtension(const std::string& path) {
  const size_t dot = path.find_last_of('.');
  const size_t slash = path.find_last_of('/');
  if (dot == std::string::npos || (slash != std::string::npos && dot < slash)) return "";
  std::string ext = path.substr(dot);
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  return ext;
}

bool IsGltfPath(const std::string& path) { return IsGlbPath(path) || LowerExtension(path) == ".gltf"; }
// VRM 0.x and 1.0 files are GLBs (glTF 2.0 binaries with VRM extensions).
bool IsGlbPath(const std::string& path) {
  const std::string ext = LowerExtension(path);
  return ext == ".glb" || ext == ".vrm" || ext == ".vrma";
}

namespace {

std::atomic<std::int64_t> parse_count{0};

// The checks and tinygltf's parse of one file (LoadGltfModel's contract), uncached.
Status ParseGltfModel(const std::string& path, tinygltf::Model* model, std::vector<std::string>* warnings,
                      std::vector<std::string>* external_files) {
  *model = tinygltf::Model();
  ++parse_count;
  const bool glb = IsGlbPath(path);
  if (!IsGltfPath(path)) return Status::Error(fmt::format("{}: expected a .gltf, .glb or .vrm file", path));
  FileBytes file;  // never zero-filled first: every byte is read into it
  if (Status s = ReadFileBytes(path, &file); !s) return s;
  const std::string_view bytes = file.view();
  if (bytes.size() > std::numeric_limits<unsigned int>::max()) {
    return Status::Error(fmt::format("{}: {} bytes; glTF files of 4 GiB or more are not supported", path, bytes.size()));
  }
  // Every check that needs no file beyond this one runs before tinygltf sees the bytes.
  GlbChunks chunks;
  if (glb) {
    if (Status s = SplitGlb(path, bytes, &chunks); !s) return s;
  }
  GltfJsonFacts facts;
  if (Status s = CheckGltfJson(path, glb ? chunks.json : bytes, glb ? &chunks : nullptr, &facts); !s) {
    return s;
  }
  const std::string folder = FolderOf(path);
  RigFiles files;
  if (Status s = ResolveExternalFiles(path, folder, facts, &files, external_files); !s) return s;

  tinygltf::TinyGLTF loader;
  loader.SetImageLoader(&KeepEmbeddedImageBytes, nullptr);
  loader.SetFsCallbacks(tinygltf::FsCallbacks{&RigFileExists, &KeepPath, &ReadRigFile, &RefuseWrite, &files});
  std::string err, warn;
  const auto* data = reinterpret_cast<const unsigned char*>(bytes.data());
  const unsigned int size = static_cast<unsigned int>(bytes.size());
  const bool ok = glb ? loader.LoadBinaryFromMemory(model, &err, &warn, data, size, folder)
                      : loader.LoadASCIIFromString(model, &err, &warn, bytes.data(), size, folder);
  if (!ok) {
    while (!err.empty() && (err.back() == '\n' || err.back() == '\r')) err.pop_back();
    for (char& c : err) {
      if (c == '\n') c = ';';
    }
    return Status::Error(fmt::format("{}: not a readable glTF 2.0 file: {}", path,
                                     err.empty() ? "unknown error" : PrintableForMessage(err, 400)));
  }
  if (glb) ReadChunkTails(chunks, facts, model);
  if (warnings) warnings->insert(warnings->end(), facts.warnings.begin(), facts.warnings.end());
  return Status::Ok();
}

struct SharedModel {
  dev_t device = 0;
  ino_t inode = 0;
  off_t size = 0;
  std::int64_t mtime_ns = 0;
  std::shared_ptr<const tinygltf::Model> model;
  std::vector<std::string> warnings, external_files;
};

std::int64_t MtimeNs(const struct stat& st) {
  return static_cast<std::int64_t>(st.st_mtim.tv_sec) * 1000000000 + st.st_mtim.tv_nsec;
}

}  // namespace

Status LoadGltfModelShared(const std::string& path, std::shared_ptr<const tinygltf::Model>* model,
                           std::vector<std::string>* warnings, std::vector<std::string>* external_files) {
  // A few rigs at most per process (batch: its targets); the oldest goes first.
  constexpr size_t kKept = 8;
  // Never destroyed: the process's exit need not free every node of the models it kept.
  static std::mutex& mutex = *new std::mutex;
  static std::vector<std::pair<std::string, SharedModel>>& kept = *new std::vector<std::pair<std::string, SharedModel>>;
  struct stat st {};
  const bool known = ::stat(path.c_str(), &st) == 0;
  auto deliver = [&](const SharedModel& m) {
    *model = m.model;
    if (warnings) warnings->insert(warnings->end(), m.warnings.begin(), m.warnings.end());
    if (external_files) external_files->insert(external_files->end(), m.external_files.begin(), m.external_files.end());
  };
  if (known) {
    std::lock_guard<std::mutex> lock(mutex);
    for (const auto& [p, m] : kept) {
      if (p == path && m.device == st.st_dev && m.inode == st.st_ino && m.size == st.st_size && m.mtime_ns == MtimeNs(st)) {
        deliver(m);
        return Status::Ok();
      }
    }
  }
  auto loaded = std::make_shared<tinygltf::Model>();
  SharedModel m;
  if (Status s = ParseGltfModel(path, loaded.get(), &m.warnings, &m.external_files); !s) return s;
  m.model = std::move(loaded);
  deliver(m);
  if (known) {
    m.device = st.st_dev;
    m.inode = st.st_ino;
    m.size = st.st_size;
    m.mtime_ns = MtimeNs(st);
    std::lock_guard<std::mutex> lock(mutex);
    kept.erase(std::remove_if(kept.begin(), kept.end(), [&](const auto& e) { return e.first == path; }), kept.end());
    if (kept.size() >= kKept) kept.erase(kept.begin());
    kept.emplace_back(path, std::move(m));
  }
  return Status::Ok();
}

Status LoadGltfModel(const std::string& path, tinygltf::Model* model, std::vector<std::string>* warnings,
                     std::vector<std::string>* external_files) {
  // A copy of the process's parse: a command reads one rig for its skeleton, its skinned
  // mesh and its output, and copying a model costs a small part of parsing it again.
  std::shared_ptr<const tinygltf::Model> shared;
  if (Status s = LoadGltfModelShared(path, &shared, warnings, external_files); !s) {
    *model = tinygltf::Model();
    return s;
  }
  *model = *shared;
  return Status::Ok();
}

std::int64_t GltfModelParseCount() { return parse_count.load(); }

Status SaveGltfModel(const tinygltf::Model& model_in, const std::string& path) {
  tinygltf::Model model = model_in;
  const bool binary = IsGlbPath(path);
  if (binary && !model.buffers.empty()) model.buffers[0].uri.clear();  // buffer 0 becomes the BIN chunk
  tinygltf::TinyGLTF writer;
  writer.SetImageWriter(&EmbedImageBytes, nullptr);
  std::ostringstream stream;
  if (!writer.WriteGltfSceneToStream(&model, stream, /*prettyPrint=*/!binary, /*writeBinary=*/binary)) {
    return Status::Error(fmt::format("{}: tinygltf could not serialise the model", path));
  }
  return WriteFileAtomic(path, stream.str());
}

namespace {

void PutU32(std::uint32_t v, unsigned char* out) {
  for (int i = 0; i < 4; ++i) out[i] = static_cast<unsigned char>((v >> (8 * i)) & 0xff);
}
std::uint32_t GetU32(const char* p) {
  std::uint32_t v = 0;
  for (int i = 3; i >= 0; --i) v = (v << 8) | static_cast<unsigned char>(p[i]);
  return v;
}

// Where the digits of buffer 0's byteLength are in tinygltf's compact JSON text: the
// top-level key "buffers" (depth 1, outside strings) opening `[{"byteLength":N`, which
// is where nlohmann's sorted keys put it. False when the text is laid out otherwise.
bool FindBuffer0ByteLength(std::string_view json, size_t* begin, size_t* end) {
  static constexpr std::string_view kKey = "\"buffers\":[{\"byteLength\":";
  int depth = 0;
  for (size_t i = 0; i < json.size(); ++i) {
    const char c = json[i];
    if (c == '"') {
      if (depth == 1 && (json[i - 1] == '{' || json[i - 1] == ',') && json.substr(i, kKey.size()) == kKey) {
        size_t k = i + kKey.size();
        const size_t digits = k;
        while (k < json.size() && json[k] >= '0' && json[k] <= '9') ++k;
        if (k == digits || k == json.size() || (json[k] != ',' && json[k] != '}')) return false;
        *begin = digits;
        *end = k;
        return true;
      }
      for (++i; i < json.size() && json[i] != '"'; ++i) {  // skip the string
        if (json[i] == '\\') ++i;
      }
    } else if (c == '{' || c == '[') {
      ++depth;
    } else if (c == '}' || c == ']') {
      --depth;
    }
  }
  return false;
}

// Buffer 0 of `model` as the BIN chunk of a GLB, written from where it is. The JSON
// is tinygltf's for the model with that buffer emptied, its byteLength then set to the
// real size: the text tinygltf makes from the whole model (same serialiser, same key
// order, numbers re-dumped exactly), and the container laid out as tinygltf lays it.
Status SaveGlbInPlace(tinygltf::Model* model, const std::string& path, bool sync) {
  std::vector<unsigned char> bin;
  std::string uri;
  std::swap(bin, model->buffers[0].data);
  std::swap(uri, model->buffers[0].uri);  // buffer 0 becomes the BIN chunk
  std::ostringstream stream;
  bool serialised = false;
  {
    tinygltf::TinyGLTF writer;
    writer.SetImageWriter(&EmbedImageBytes, nullptr);
    serialised = writer.WriteGltfSceneToStream(model, stream, /*prettyPrint=*/false, /*writeBinary=*/true);
  }
  std::swap(bin, model->buffers[0].data);
  std::swap(uri, model->buffers[0].uri);
  if (!serialised) return Status::Error(fmt::format("{}: tinygltf could not serialise the model", path));
  const std::vector<unsigned char>& data = model->buffers[0].data;
  const std::string empty_glb = stream.str();
  if (empty_glb.size() < 20) return Status::Error(fmt::format("{}: tinygltf wrote no GLB header", path));
  std::string_view json_text(empty_glb.data() + 20, std::min<size_t>(GetU32(empty_glb.data() + 12), empty_glb.size() - 20));
  while (!json_text.empty() && json_text.back() == ' ') json_text.remove_suffix(1);  // chunk padding
  // The text with the real byteLength spliced in: what nlohmann's dump of the parsed text
  // gives (the text is that dump already), without parsing it again; any other layout
  // takes the parse.
  std::string json;
  size_t length_begin = 0, length_end = 0;
  if (FindBuffer0ByteLength(json_text, &length_begin, &length_end)) {
    const std::string length = std::to_string(data.size());
    json.reserve(json_text.size() + length.size());
    json.append(json_text.substr(0, length_begin)).append(length).append(json_text.substr(length_end));
  } else {
    nlohmann::json root = nlohmann::json::parse(json_text, nullptr, false);
    if (!root.is_object() || !root.contains("buffers") || !root["buffers"].is_array() || root["buffers"].empty()) {
      return Status::Error(fmt::format("{}: tinygltf wrote a JSON chunk without buffers", path));
    }
    root["buffers"][0]["byteLength"] = data.size();
    json = root.dump();
  }
  const std::uint64_t json_padded = (json.size() + 3) / 4 * 4;
  const std::uint64_t bin_padded = (static_cast<std::uint64_t>(data.size()) + 3) / 4 * 4;
  const std::uint64_t total = 12 + 8 + json_padded + (data.empty() ? 0 : 8 + bin_padded);
  if (total > 0xFFFFFFFFull) {
    return Status::Error(fmt::format("{}: the GLB would be {} bytes; a GLB holds at most 4294967295 (its length is "
                                     "32 bits); write a shorter clip or .bvh",
                                     path, total));
  }
  unsigned char header[20];
  std::memcpy(header, "glTF", 4);
  PutU32(2, header + 4);
  PutU32(static_cast<std::uint32_t>(total), header + 8);
  PutU32(static_cast<std::uint32_t>(json_padded), header + 12);
  PutU32(0x4E4F534A, header + 16);  // "JSON"
  const std::string json_pad(json_padded - json.size(), ' ');
  unsigned char bin_header[8];
  PutU32(static_cast<std::uint32_t>(bin_padded), bin_header);
  PutU32(0x004E4942, bin_header + 4);  // "BIN\0"
  const unsigned char zeros[4] = {0, 0, 0, 0};
  AtomicFile file;
  if (Status s = file.Open(path); !s) return s;
  file.set_sync(sync);
  std::FILE* out = file.stream();
  bool ok = std::fwrite(header, 1, sizeof header, out) == sizeof header &&
            std::fwrite(json.data(), 1, json.size(), out) == json.size() &&
            std::fwrite(json_pad.data(), 1, json_pad.size(), out) == json_pad.size();
  if (ok && !data.empty()) {
    ok = std::fwrite(bin_header, 1, sizeof bin_header, out) == sizeof bin_header &&
         std::fwrite(data.data(), 1, data.size(), out) == data.size() &&
         std::fwrite(zeros, 1, bin_padded - data.size(), out) == bin_padded - data.size();
  }
  if (!ok) return Status::Error(fmt::format("{}: write failed: {}", path, std::strerror(errno)));
  return file.Commit();
}

}  // namespace

Status SaveGltfModelInPlace(tinygltf::Model* model, const std::string& path, bool sync) {
  if (!IsGlbPath(path) || model->buffers.empty()) {
    // .gltf: buffers become data URIs in the text, which tinygltf builds from the model
    // itself (no copy of the model first, as SaveGltfModel needs for .glb).
    if (IsGlbPath(path)) return SaveGltfModel(*model, path);
    tinygltf::TinyGLTF writer;
    writer.SetImageWriter(&EmbedImageBytes, nullptr);
    std::ostringstream stream;
    if (!writer.WriteGltfSceneToStream(model, stream, /*prettyPrint=*/true, /*writeBinary=*/false)) {
      return Status::Error(fmt::format("{}: tinygltf could not serialise the model", path));
    }
    return WriteFileAtomic(path, stream.str());
  }
  return SaveGlbInPlace(model, path, sync);
}

Eigen::Matrix4d GltfNodeLocalMatrix(const tinygltf::Node& node) {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  if (node.matrix.size() == 16) {
    for (int col = 0; col < 4; ++col) {
      for (int row = 0; row < 4; ++row) m(row, col) = node.matrix[col * 4 + row];  // glTF is column-major
    }
    return m;
  }
  Eigen::Vector3d t = Eigen::Vector3d::Zero(), s = Eigen::Vector3d::Ones();
  Quat r = Quat::Identity();
  if (node.translation.size() == 3) t = Eigen::Vector3d(node.translation[0], node.translation[1], node.translation[2]);
  if (node.scale.size() == 3) s = Eigen::Vector3d(node.scale[0], node.scale[1], node.scale[2]);
  if (node.rotation.size() == 4) {
    r = QuatFromXyzw(node.rotation[0], node.rotation[1], node.rotation[2], node.rotation[3]);
    if (r.norm() > 0) r.normalize();
  }
  m.block<3, 3>(0, 0) = r.toRotationMatrix() * s.asDiagonal();
  m.block<3, 1>(0, 3) = t;
  return m;
}

}  // namespace bvhfit
