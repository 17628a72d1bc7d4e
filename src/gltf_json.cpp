#include "src/gltf_json.h"

#include <algorithm>
#include <cstdint>
#include <sstream>

#include <tiny_gltf.h>

namespace bvhfit {

Status GlbJsonText(const tinygltf::Model& model, std::string* json) {
  tinygltf::Model copy;
  const tinygltf::Model* m = &model;
  if (!model.buffers.empty() && (!model.buffers[0].data.empty() || !model.buffers[0].uri.empty())) {
    copy = model;
    copy.buffers[0].data.clear();
    copy.buffers[0].uri.clear();
    m = &copy;
  }
  std::ostringstream stream;
  tinygltf::TinyGLTF writer;
  if (!writer.WriteGltfSceneToStream(m, stream, /*prettyPrint=*/false, /*writeBinary=*/true)) {
    return Status::Error("tinygltf could not serialise the model");
  }
  const std::string glb = stream.str();
  if (glb.size() < 20) return Status::Error("tinygltf wrote no GLB header");
  std::uint32_t length = 0;
  for (int i = 3; i >= 0; --i) length = (length << 8) | static_cast<unsigned char>(glb[12 + static_cast<size_t>(i)]);
  json->assign(glb, 20, std::min<size_t>(length, glb.size() - 20));
  while (!json->empty() && json->back() == ' ') json->pop_back();  // chunk padding
  return Status::Ok();
}

}  // namespace bvhfit
