// Reading a glTF file's accessors back in the tests, independently of the writers.
#pragma once

#include <cstring>
#include <vector>

#include <gtest/gtest.h>
#include <tiny_gltf.h>

namespace bvhfit::testing {

// The float accessor `accessor_index` as a flat array (count x components), honouring its
// buffer view's stride.
inline std::vector<float> ReadFloats(const tinygltf::Model& model, int accessor_index) {
  const tinygltf::Accessor& a = model.accessors[accessor_index];
  const tinygltf::BufferView& v = model.bufferViews[a.bufferView];
  const int components = tinygltf::GetNumComponentsInType(a.type);
  std::vector<float> out(a.count * components);
  EXPECT_EQ(a.componentType, TINYGLTF_COMPONENT_TYPE_FLOAT);
  const size_t stride = v.byteStride ? v.byteStride : components * sizeof(float);
  for (size_t i = 0; i < a.count; ++i) {
    std::memcpy(&out[i * components], model.buffers[v.buffer].data.data() + v.byteOffset + a.byteOffset + i * stride,
                components * sizeof(float));
  }
  return out;
}

}  // namespace bvhfit::testing
