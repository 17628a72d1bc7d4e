// Checks on a glTF/GLB file that run before tinygltf sees it. tinygltf 2.7 parses
// nested JSON recursively (20,000 levels crash it), narrows 64-bit indices to int,
// reads any file a uri names (percent-decoded, through links, even from the working
// folder) and blames a short JSON chunk on the BIN chunk. Everything here works on the
// bytes or on the JSON, without recursion over untrusted nesting, and names the file and,
// where there is one, the line and column.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "src/status.h"

namespace bvhfit {

// Limits for glTF rigs. Nodes and levels are the BVH reader's (src/bvh.h BvhReadOptions):
// later stages are not meant for more. Real glTF JSON nests about 8 levels (extras may
// add a few); the limit only bounds hostile input.
inline constexpr int kMaxGltfJsonDepth = 64;  // nested JSON arrays and objects
inline constexpr int kMaxGltfNodes = 10000;   // entries of `nodes` (so also joints of a skin)
inline constexpr int kMaxGltfLevels = 1024;   // nodes on the path from a root to a rig node

// A GLB's chunks, as views into the file's bytes.
struct GlbChunks {
  std::string_view json;
  bool has_bin = false;
  std::string_view bin;  // the BIN chunk's data (its 8-byte header excluded)
};

// The GLB container: magic, version 2, total length, the JSON chunk and an optional BIN
// chunk, every length checked against the bytes present and the 4-byte chunk alignment.
Status SplitGlb(const std::string& path, std::string_view bytes, GlbChunks* out);

// Refuses JSON nested deeper than `max_depth` (arrays and objects; strings and their
// escapes are skipped), naming the line, column and byte offset where it goes too deep.
// `byte_base` is added to the offset in the message (20 for a GLB's JSON chunk).
Status CheckJsonDepth(const std::string& path, std::string_view json, int max_depth, std::size_t byte_base = 0);

// A buffer or image that names a file (not an embedded data: uri).
struct GltfExternalUri {
  const char* kind = "";       // "buffer" or "image"
  int index = 0;
  std::string uri;             // as written
  std::string relative_path;   // percent-decoded, relative to the glTF's folder
  std::string tinygltf_decoded;  // the file name tinygltf 2.7 decodes the uri to (its own decoder)
};

// What the JSON check found that the loader needs afterwards.
struct GltfJsonFacts {
  std::vector<GltfExternalUri> external;
  // GLB buffers (no uri) whose bufferViews reach past the declared byteLength but stay in
  // the BIN chunk: the loader reads them from the chunk.
  std::vector<int> buffers_reading_chunk_tail;
  std::vector<std::string> warnings;
};

// The JSON text of a .gltf or of a GLB's JSON chunk: depth, syntax (located), the fields
// a rig is built from (indices in range, vectors of numbers), the node count, buffer
// views inside their buffers (`glb`: the file's chunks, nullptr for a .gltf), and uris that can only name files below the glTF's folder (no '..', no absolute
// path, no scheme, decoded first). Touches no file.
Status CheckGltfJson(const std::string& path, std::string_view json, const GlbChunks* glb, GltfJsonFacts* facts);

// Where an external uri's file really is: every link on the way is resolved and must stay
// inside `folder`. kMissing means nothing of that name exists inside the folder (and no
// link was needed to find that out); kOutside also covers links that lead nowhere, so the
// answer never depends on what exists outside the folder.
enum class UriPlace { kInside, kMissing, kOutside };
UriPlace ResolveInFolder(const std::string& folder, const std::string& relative_path, std::string* real_path);

}  // namespace bvhfit
