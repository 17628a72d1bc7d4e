#include "src/gltf_model.h"

#include <algorithm>
#include <cctype>
#include <sstream>

#include <fmt/format.h>
#include <tiny_gltf.h>

#include "src/io.h"
#include "src/quat_io.h"

namespace bvhfit {
namespace {

std::string LowerExtension(const std::string& path) {
  const size_t dot = path.find_last_of('.');
  const size_t slash = path.find_last_of('/');
  if (dot == std::string::npos || (slash != std::string::npos && dot < slash)) return "";
  std::string ext = path.substr(dot);
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  return ext;
}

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

}  // namespace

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
