#include "src/gltf_model.h"

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <cstdint>
#include <string_view>
#include <utility>
#include <sstream>

#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <tiny_gltf.h>

#include "src/io.h"
#include "src/quat_io.h"

namespace bvhfit {
namespace {


// Keeps the encoded bytes instead of decoding: bvhfit never looks at pixels, and a
// decode + re-encode would change (and usually grow) every texture.
bool KeepImageBytes(tinygltf::Image* image, const int, std::string*, std::string*, int, int,
                    const unsigned char* bytes, int size, void*) {
  image->image.assign(bytes, bytes + size);
  image->as_is = true;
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

// Images that came from a URI (data: or an external file) are written back as a data URI
// of their original bytes, so the output is self-contained wherever it is written.
// Images in a bufferView are not passed here by tinygltf (they stay in their bufferView).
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


// The glTF JSON text: the whole .gltf, or the JSON chunk of a .glb. Empty when the
// container is broken (tinygltf then says how).
std::string_view GltfJsonText(const std::string& bytes, bool glb) {
  if (!glb) return bytes;
  if (bytes.size() < 20 || bytes.compare(0, 4, "glTF") != 0 || bytes.compare(16, 4, "JSON") != 0) return {};
  std::uint32_t length = 0;
  for (int i = 0; i < 4; ++i) length |= static_cast<std::uint32_t>(static_cast<unsigned char>(bytes[12 + i])) << (8 * i);
  if (length > bytes.size() - 20) return {};
  return std::string_view(bytes).substr(20, length);
}

// What tinygltf 2.7 reads without a word: an index of 2^40 narrowed to int (node 0), an
// array of numbers with a string in it dropped (identity rotation). Checked here on the
// JSON itself, for the fields the rig is built from. Messages name the JSON path.
class GltfJsonCheck {
 public:
  GltfJsonCheck(const std::string& path, const nlohmann::json& root) : path_(path), root_(root) {}

  Status Run() {
    const int nodes = Count("nodes");
    if (Status s = Each("nodes", [&](const nlohmann::json& node, const std::string& at) -> Status {
          if (Status s = Indices(node, "children", at, nodes, "nodes"); !s) return s;
          static const std::pair<const char*, size_t> kVectors[] = {
              {"translation", 3}, {"rotation", 4}, {"scale", 3}, {"matrix", 16}};
          for (const auto& [field, n] : kVectors) {
            if (Status s = Numbers(node, field, n, at); !s) return s;
          }
          if (Status s = Index(node, "skin", at, Count("skins"), "skins"); !s) return s;
          return Index(node, "mesh", at, Count("meshes"), "meshes");
        });
        !s) {
      return s;
    }
    if (Status s = Each("skins", [&](const nlohmann::json& skin, const std::string& at) -> Status {
          if (Status s = Indices(skin, "joints", at, nodes, "nodes"); !s) return s;
          if (Status s = Index(skin, "skeleton", at, nodes, "nodes"); !s) return s;
          return Index(skin, "inverseBindMatrices", at, Count("accessors"), "accessors");
        });
        !s) {
      return s;
    }
    if (Status s = Each("scenes", [&](const nlohmann::json& scene, const std::string& at) {
          return Indices(scene, "nodes", at, nodes, "nodes");
        });
        !s) {
      return s;
    }
    return Index(root_, "scene", "", Count("scenes"), "scenes");
  }

 private:
  int Count(const char* array) const {
    const auto it = root_.find(array);
    return it != root_.end() && it->is_array() ? static_cast<int>(it->size()) : 0;
  }
  Status Fail(const std::string& at, const std::string& what) const {
    return Status::Error(fmt::format("{}: {}: {}", path_, at, what));
  }
  template <typename Fn>
  Status Each(const char* array, Fn fn) const {
    const auto it = root_.find(array);
    if (it == root_.end()) return Status::Ok();
    if (!it->is_array()) return Fail(array, "expected an array");
    for (size_t i = 0; i < it->size(); ++i) {
      const nlohmann::json& item = (*it)[i];
      const std::string at = fmt::format("{}[{}]", array, i);
      if (!item.is_object()) return Fail(at, "expected an object");
      if (Status s = fn(item, at); !s) return s;
    }
    return Status::Ok();
  }
  static std::string Kind(const nlohmann::json& v) {
    return v.is_string() ? "a string" : v.is_boolean() ? "a boolean" : v.is_null() ? "null"
         : v.is_array() ? "an array" : v.is_object() ? "an object" : v.is_number_float() ? "a fraction" : "a number";
  }
  Status IndexValue(const nlohmann::json& v, const std::string& at, int count, const char* array) const {
    if (!v.is_number_integer()) return Fail(at, fmt::format("expected an index into {}, found {}", array, Kind(v)));
    const bool negative = v.is_number_unsigned() ? false : v.get<std::int64_t>() < 0;
    if (negative || (v.is_number_unsigned() ? v.get<std::uint64_t>() >= static_cast<std::uint64_t>(count)
                                            : v.get<std::int64_t>() >= count)) {
      return Fail(at, fmt::format("index {} is out of range; expected 0..{} ({} has {} entries)", v.dump(), count - 1,
                                  array, count));
    }
    return Status::Ok();
  }
  Status Index(const nlohmann::json& object, const char* field, const std::string& at, int count,
               const char* array) const {
    const auto it = object.find(field);
    if (it == object.end()) return Status::Ok();
    return IndexValue(*it, at.empty() ? field : at + "." + field, count, array);
  }
  Status Indices(const nlohmann::json& object, const char* field, const std::string& at, int count,
                 const char* array) const {
    const auto it = object.find(field);
    if (it == object.end()) return Status::Ok();
    const std::string where = at + "." + field;
    if (!it->is_array()) return Fail(where, fmt::format("expected an array of indices into {}", array));
    for (size_t i = 0; i < it->size(); ++i) {
      if (Status s = IndexValue((*it)[i], fmt::format("{}[{}]", where, i), count, array); !s) return s;
    }
    return Status::Ok();
  }
  Status Numbers(const nlohmann::json& object, const char* field, size_t n, const std::string& at) const {
    const auto it = object.find(field);
    if (it == object.end()) return Status::Ok();
    const std::string where = at + "." + field;
    if (!it->is_array() || it->size() != n) return Fail(where, fmt::format("expected an array of {} numbers", n));
    for (size_t i = 0; i < n; ++i) {
      const nlohmann::json& v = (*it)[i];
      if (!v.is_number()) return Fail(fmt::format("{}[{}]", where, i), "expected a number, found " + Kind(v));
    }
    return Status::Ok();
  }

  const std::string& path_;
  const nlohmann::json& root_;
};

}  // namespace

std::string LowerExtension(const std::string& path) {
  const size_t dot = path.find_last_of('.');
  const size_t slash = path.find_last_of('/');
  if (dot == std::string::npos || (slash != std::string::npos && dot < slash)) return "";
  std::string ext = path.substr(dot);
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  return ext;
}

bool IsGltfPath(const std::string& path) {
  const std::string ext = LowerExtension(path);
  return ext == ".gltf" || ext == ".glb";
}
bool IsGlbPath(const std::string& path) { return LowerExtension(path) == ".glb"; }

Status LoadGltfModel(const std::string& path, tinygltf::Model* model) {
  tinygltf::TinyGLTF loader;
  loader.SetImageLoader(&KeepImageBytes, nullptr);
  std::string err, warn;
  *model = tinygltf::Model();
  bool ok = false;
  {
    std::string probe;
    if (Status s = ReadFileToString(path, &probe); !s) return s;  // a clear "cannot open" first
    // Unparsable JSON is left to tinygltf, whose message says where it broke.
    const nlohmann::json root = nlohmann::json::parse(GltfJsonText(probe, IsGlbPath(path)), nullptr, false);
    if (root.is_object()) {
      if (Status s = GltfJsonCheck(path, root).Run(); !s) return s;
    }
  }
  if (IsGlbPath(path)) {
    ok = loader.LoadBinaryFromFile(model, &err, &warn, path);
  } else if (LowerExtension(path) == ".gltf") {
    ok = loader.LoadASCIIFromFile(model, &err, &warn, path);
  } else {
    return Status::Error(fmt::format("{}: expected a .gltf or .glb file", path));
  }
  if (!ok) {
    while (!err.empty() && (err.back() == '\n' || err.back() == '\r')) err.pop_back();
    for (char& c : err) {
      if (c == '\n') c = ';';
    }
    return Status::Error(fmt::format("{}: not a readable glTF 2.0 file: {}", path, err.empty() ? "unknown error" : err));
  }
  return Status::Ok();
}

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

// Buffer 0 of `model` as the BIN chunk of a GLB, written from where it is. The JSON
// is tinygltf's for the model with that buffer emptied, its byteLength then set to the
// real size: the text tinygltf makes from the whole model (same serialiser, same key
// order, numbers re-dumped exactly), and the container laid out as tinygltf lays it.
Status SaveGlbInPlace(tinygltf::Model* model, const std::string& path) {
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
  nlohmann::json root = nlohmann::json::parse(json_text, nullptr, false);
  if (!root.is_object() || !root.contains("buffers") || !root["buffers"].is_array() || root["buffers"].empty()) {
    return Status::Error(fmt::format("{}: tinygltf wrote a JSON chunk without buffers", path));
  }
  root["buffers"][0]["byteLength"] = data.size();
  const std::string json = root.dump();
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

Status SaveGltfModelInPlace(tinygltf::Model* model, const std::string& path) {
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
  return SaveGlbInPlace(model, path);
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
