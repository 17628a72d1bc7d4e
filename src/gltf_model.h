// Loading and saving whole glTF 2.0 models with tinygltf, keeping everything the file
// holds (images stay in their encoded bytes, never decoded and re-encoded). Only .cpp
// files that really need tinygltf's types include <tiny_gltf.h>; this header only
// forward-declares them.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "src/status.h"

namespace tinygltf {
class Model;
class Node;
}  // namespace tinygltf

namespace bvhfit {

// The file name's extension with its dot, lower case (".glb"), or "" when it has none.
// Output writers dispatch on it too.
std::string LowerExtension(const std::string& path);

// The one list of glTF extensions: ".gltf", and the binaries ".glb", ".vrm" (VRM 0.x
// and 1.0 are GLBs) and ".vrma" (VRM Animation, tools/app/output_vrma.h), any case.
bool IsGltfPath(const std::string& path);
bool IsGlbPath(const std::string& path);

// Loads .gltf or .glb/.vrm by extension, after the checks of src/gltf_check.h. External
// buffers are read only from the file's own folder (links resolved); external images are
// never read and keep their uri; images embedded as data: uris keep their original
// bytes (Image::as_is), so saving does not re-encode them. Errors name the file;
// `warnings` (optional) gets what was tolerated; `external_files` (optional) the real
// paths of the buffer and image files the model refers to (outputs must never replace them).
// Parses through LoadGltfModelShared's cache: a file the process has already parsed (and
// that is unchanged) is copied, not parsed again.
Status LoadGltfModel(const std::string& path, tinygltf::Model* model, std::vector<std::string>* warnings = nullptr,
                     std::vector<std::string>* external_files = nullptr);

// LoadGltfModel once per file per process: every caller gets the same model while the
// file is unchanged (same device, inode, size and modification time, checked on every
// call), so a command that reads a rig for its skeleton, its rest floor and its glTF
// output parses it once, and a batch once for all its clips. Thread-safe; failures are
// not kept. `warnings` and `external_files` as LoadGltfModel's.
Status LoadGltfModelShared(const std::string& path, std::shared_ptr<const tinygltf::Model>* model,
                           std::vector<std::string>* warnings = nullptr,
                           std::vector<std::string>* external_files = nullptr);

// Writes the model (.glb: one BIN chunk for buffer 0; .gltf: buffers as data URIs) through
// a temporary file renamed into place. Images embedded in the input (data: uris, buffer
// views) stay embedded; external image uris are written as they were (never read).
Status SaveGltfModel(const tinygltf::Model& model, const std::string& path);

// The same file as SaveGltfModel, byte for byte, without copying the buffers: for .glb
// the bytes of buffer 0 go from model->buffers[0].data straight to the BIN chunk (the
// JSON chunk is made without them and given their byteLength), so writing a large
// animation needs no memory beyond the model. `model` is unchanged on return. Refuses a
// .glb over 4 GiB (the container's 32-bit length) before writing anything.
// `sync` false: a .glb is not fsynced (AtomicFile::set_sync); the caller makes it durable.
Status SaveGltfModelInPlace(tinygltf::Model* model, const std::string& path, bool sync = true);

// How many times this process has parsed a glTF file (checks + tinygltf), for tests that
// a file it already holds is not parsed again.
std::int64_t GltfModelParseCount();

// The node's local matrix (its `matrix`, else T * R * S), column vectors.
Eigen::Matrix4d GltfNodeLocalMatrix(const tinygltf::Node& node);

}  // namespace bvhfit
