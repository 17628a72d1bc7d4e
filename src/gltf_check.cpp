#include "src/gltf_check.h"

#include <limits.h>
#include <stdlib.h>
#include <sys/stat.h>

#include <algorithm>
#include <cctype>
#include <set>
#include <utility>

#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <tiny_gltf.h>

#include "src/bvh.h"  // PrintableForMessage

namespace bvhfit {
namespace {

std::uint32_t ReadU32(std::string_view bytes, std::size_t at) {
  std::uint32_t v = 0;
  for (int i = 0; i < 4; ++i) v |= static_cast<std::uint32_t>(static_cast<unsigned char>(bytes[at + i])) << (8 * i);
  return v;
}

// "path:line:column: what (byte N)" for a .gltf; a GLB's JSON chunk is not a text file,
// so its line and column are given as a position inside the chunk.
Status JsonError(const std::string& path, std::string_view json, std::size_t offset, std::size_t byte_base,
                 const std::string& what) {
  int line = 1;
  std::size_t line_start = 0;
  for (std::size_t i = 0; i < offset && i < json.size(); ++i) {
    if (json[i] == '\n') {
      ++line;
      line_start = i + 1;
    }
  }
  const int column = static_cast<int>(offset - line_start) + 1;
  if (byte_base == 0) return Status::AtLocation(path, line, column, fmt::format("{} (byte {})", what, offset));
  return Status::Error(fmt::format("{}: JSON chunk line {}, column {} (byte {} of the file): {}", path, line, column,
                                   byte_base + offset, what));
}

// nlohmann's "[json.exception.parse_error.101] parse error at line 1, column 2: syntax
// error ...; last read: '...'" without its prefix, position (given by JsonError) and the
// quoted input (any length, any bytes).
std::string ParseErrorWhat(const std::string& what) {
  std::string s = what;
  const std::size_t column = s.find("column ");
  if (column != std::string::npos) {
    const std::size_t colon = s.find(": ", column);
    if (colon != std::string::npos) s = s.substr(colon + 2);
  }
  const std::size_t last_read = s.find("; last read");
  if (last_read != std::string::npos) s.resize(last_read);
  return PrintableForMessage(s, 160);
}

// The uri as tinygltf 2.7 turns it into a file name (its dlib::urldecode: '+' is a space,
// '%' plus two characters is one byte, non-hex digits counting as 0), so the loader can
// recognise the path tinygltf asks for.
int TinygltfHexDigit(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return 0;
}
std::string TinygltfDecode(const std::string& uri) {
  std::string out;
  for (std::size_t i = 0; i < uri.size(); ++i) {
    if (uri[i] == '+') {
      out += ' ';
    } else if (uri[i] == '%' && uri.size() > i + 2) {
      out += static_cast<char>((TinygltfHexDigit(uri[i + 1]) << 4) | TinygltfHexDigit(uri[i + 2]));
      i += 2;
    } else {
      out += uri[i];
    }
  }
  return out;
}

bool IsHex(char c) { return std::isxdigit(static_cast<unsigned char>(c)) != 0; }

// RFC 3986 percent-decoding; false on a '%' not followed by two hex digits.
bool PercentDecode(const std::string& uri, std::string* out) {
  out->clear();
  for (std::size_t i = 0; i < uri.size(); ++i) {
    if (uri[i] != '%') {
      *out += uri[i];
      continue;
    }
    if (i + 2 >= uri.size() || !IsHex(uri[i + 1]) || !IsHex(uri[i + 2])) return false;
    *out += static_cast<char>((TinygltfHexDigit(uri[i + 1]) << 4) | TinygltfHexDigit(uri[i + 2]));
    i += 2;
  }
  return true;
}

// "scheme:" at the start of a uri (RFC 3986: a letter, then letters, digits, + - .).
bool HasScheme(const std::string& uri) {
  if (uri.empty() || !std::isalpha(static_cast<unsigned char>(uri[0]))) return false;
  for (char c : uri) {
    if (c == ':') return true;
    if (!std::isalnum(static_cast<unsigned char>(c)) && c != '+' && c != '-' && c != '.') return false;
  }
  return false;
}

std::vector<std::string> PathComponents(const std::string& relative) {
  std::vector<std::string> parts;
  std::size_t start = 0;
  while (start <= relative.size()) {
    const std::size_t slash = std::min(relative.find('/', start), relative.size());
    const std::string part = relative.substr(start, slash - start);
    if (!part.empty() && part != ".") parts.push_back(part);
    start = slash + 1;
  }
  return parts;
}

// A buffer's or image's uri that names a file: decoded and refused unless it can only
// name a file below the glTF's folder (links are resolved later, ResolveInFolder).
Status CheckExternalUri(const std::string& path, const char* kind, int index, const std::string& uri,
                        GltfExternalUri* out) {
  const std::string where = fmt::format("{}: {}s[{}].uri '{}'", path, kind, index, PrintableForMessage(uri, 80));
  auto refuse = [&](const std::string& why) {
    return Status::Error(fmt::format("{} {}; only files in the rig's folder (or below it) are read", where, why));
  };
  std::string decoded;
  if (!PercentDecode(uri, &decoded)) return Status::Error(where + ": malformed percent-encoding; expected %XX (two hex digits)");
  if (decoded.empty()) return Status::Error(where + ": expected a file name or a data: uri");
  if (decoded.find('\0') != std::string::npos) return Status::Error(where + ": the decoded file name holds a NUL byte");
  if (HasScheme(uri)) return refuse("is a URL, not a file in the rig's folder");
  if (decoded[0] == '/') return refuse("is an absolute path, outside the rig's folder");
  std::string relative;
  for (const std::string& part : PathComponents(decoded)) {
    if (part == "..") return refuse("leads out of the rig's folder ('..', after percent-decoding)");
    relative += (relative.empty() ? "" : "/") + part;
  }
  if (relative.empty()) return Status::Error(where + ": names the rig's folder itself; expected a file");
  out->kind = kind;
  out->index = index;
  out->uri = uri;
  out->relative_path = relative;
  out->tinygltf_decoded = TinygltfDecode(uri);
  return Status::Ok();
}

// The fields tinygltf 2.7 reads without a word (an index of 2^40 narrowed to int, an
// array of numbers with a string in it dropped), the limits, buffer views inside their
// buffers and the uris, checked on the JSON itself. Messages name the JSON path.
class GltfJsonCheck {
 public:
  GltfJsonCheck(const std::string& path, const nlohmann::json& root, const GlbChunks* glb, GltfJsonFacts* facts)
      : path_(path), root_(root), glb_(glb), facts_(facts) {}

  Status Run() {
    const int nodes = Count("nodes");
    if (nodes > kMaxGltfNodes) {
      return Fail("nodes", fmt::format("{} entries; expected at most {} (the rig limit, as for BVH joints)", nodes,
                                       kMaxGltfNodes));
    }
    if (Status s = Nodes(nodes); !s) return s;
    if (Status s = Skins(nodes); !s) return s;
    if (Status s = Each("scenes", [&](const nlohmann::json& scene, const std::string& at) {
          return Indices(scene, "nodes", at, nodes, "nodes");
        });
        !s) {
      return s;
    }
    if (Status s = Index(root_, "scene", "", Count("scenes"), "scenes"); !s) return s;
    if (Status s = Buffers(); !s) return s;
    if (Status s = BufferViews(); !s) return s;
    if (Status s = Accessors(); !s) return s;
    if (Status s = Images(); !s) return s;
    TailWarning();
    return Status::Ok();
  }

 private:
  Status Nodes(int nodes) const {
    return Each("nodes", [&](const nlohmann::json& node, const std::string& at) -> Status {
      if (Status s = Indices(node, "children", at, nodes, "nodes"); !s) return s;
      static const std::pair<const char*, size_t> kVectors[] = {
          {"translation", 3}, {"rotation", 4}, {"scale", 3}, {"matrix", 16}};
      for (const auto& [field, n] : kVectors) {
        if (Status s = Numbers(node, field, n, at); !s) return s;
      }
      if (Status s = Index(node, "skin", at, Count("skins"), "skins"); !s) return s;
      return Index(node, "mesh", at, Count("meshes"), "meshes");
    });
  }
  Status Skins(int nodes) const {
    return Each("skins", [&](const nlohmann::json& skin, const std::string& at) -> Status {
      if (Status s = Indices(skin, "joints", at, nodes, "nodes"); !s) return s;
      if (Status s = Index(skin, "skeleton", at, nodes, "nodes"); !s) return s;
      return Index(skin, "inverseBindMatrices", at, Count("accessors"), "accessors");
    });
  }

  // Each buffer's byte count, and which bytes a view on it may cover: the declared
  // byteLength, or for a GLB's BIN chunk buffer the whole chunk (three.js reads a
  // chunk longer than the declared length, and so do we, with a warning).
  Status Buffers() {
    return Each("buffers", [&](const nlohmann::json& buffer, const std::string& at) -> Status {
      std::uint64_t length = 0;
      if (Status s = ByteCount(buffer, "byteLength", at, true, &length); !s) return s;
      const int index = static_cast<int>(declared_.size());
      declared_.push_back(length);
      available_.push_back(length);
      chunk_buffer_.push_back(false);
      const auto uri = buffer.find("uri");
      if (uri == buffer.end()) {
        if (!glb_) return Fail(at, "expected a uri (only a GLB buffer may use the BIN chunk)");
        if (!glb_->has_bin) return Fail(at, "has no uri and the GLB has no BIN chunk");
        if (length > glb_->bin.size()) {
          return Fail(at + ".byteLength", fmt::format("{} bytes; the GLB's BIN chunk holds only {}", length,
                                                      glb_->bin.size()));
        }
        available_.back() = glb_->bin.size();
        chunk_buffer_.back() = true;
        return Status::Ok();
      }
      return Uri(*uri, "buffer", index, at);
    });
  }
  Status BufferViews() {
    return Each("bufferViews", [&](const nlohmann::json& view, const std::string& at) -> Status {
      if (view.find("buffer") == view.end()) return Fail(at, "expected a buffer index");
      if (Status s = Index(view, "buffer", at, static_cast<int>(declared_.size()), "buffers"); !s) return s;
      std::uint64_t offset = 0, length = 0;
      if (Status s = ByteCount(view, "byteOffset", at, false, &offset); !s) return s;
      if (Status s = ByteCount(view, "byteLength", at, true, &length); !s) return s;
      const int b = view["buffer"].get<int>();
      const int index = static_cast<int>(view_in_tail_.size());
      if (length > available_[b] || offset > available_[b] - length) {
        return Fail(at, fmt::format("byteOffset {} + byteLength {} runs past the end of buffers[{}] ({} bytes{})",
                                    offset, length, b, available_[b], chunk_buffer_[b] ? ", the BIN chunk" : ""));
      }
      const bool tail = offset + length > declared_[b];
      view_in_tail_.push_back(tail);
      if (tail) {
        tail_views_.push_back(index);
        if (std::find(facts_->buffers_reading_chunk_tail.begin(), facts_->buffers_reading_chunk_tail.end(), b) ==
            facts_->buffers_reading_chunk_tail.end()) {
          facts_->buffers_reading_chunk_tail.push_back(b);
        }
      }
      return Status::Ok();
    });
  }
  Status Accessors() {
    int index = 0;
    return Each("accessors", [&](const nlohmann::json& accessor, const std::string& at) -> Status {
      const int i = index++;
      if (Status s = Index(accessor, "bufferView", at, static_cast<int>(view_in_tail_.size()), "bufferViews"); !s) {
        return s;
      }
      const auto view = accessor.find("bufferView");
      if (view != accessor.end() && view_in_tail_[view->get<int>()]) {
        tail_accessors_.push_back(i);
      }
      return Status::Ok();
    });
  }
  Status Images() {
    int index = 0;
    return Each("images", [&](const nlohmann::json& image, const std::string& at) -> Status {
      const int i = index++;
      if (Status s = Index(image, "bufferView", at, static_cast<int>(view_in_tail_.size()), "bufferViews"); !s) {
        return s;
      }
      const auto uri = image.find("uri");
      return uri == image.end() ? Status::Ok() : Uri(*uri, "image", i, at);
    });
  }
  Status Uri(const nlohmann::json& uri, const char* kind, int index, const std::string& at) {
    if (!uri.is_string()) return Fail(at + ".uri", "expected a string, found " + Kind(uri));
    const std::string& text = uri.get_ref<const std::string&>();
    if (tinygltf::IsDataURI(text)) return Status::Ok();  // embedded: decoded by tinygltf, size-checked
    if (text.rfind("data:", 0) == 0) {
      // Embedded, in a media type tinygltf 2.7 does not decode (image/webp, ...): it
      // would look for a file of that name. An image keeps the uri as written.
      if (std::string(kind) == "image") return Status::Ok();
      return Fail(at + ".uri", "a data: uri that is not base64 application/octet-stream or application/gltf-buffer; "
                               "expected one of those (or a file name)");
    }
    GltfExternalUri external;
    if (Status s = CheckExternalUri(path_, kind, index, text, &external); !s) return s;
    facts_->external.push_back(std::move(external));
    return Status::Ok();
  }

  static std::string List(const std::vector<int>& items) {
    std::string s;
    for (size_t i = 0; i < items.size() && i < 8; ++i) s += (i ? ", " : "") + std::to_string(items[i]);
    if (items.size() > 8) s += fmt::format(" and {} more", items.size() - 8);
    return s;
  }
  void TailWarning() {
    if (tail_views_.empty()) return;
    std::string buffers;
    for (int b : facts_->buffers_reading_chunk_tail) {
      buffers += fmt::format("{}buffers[{}] (byteLength {})", buffers.empty() ? "" : ", ", b, declared_[b]);
    }
    const std::string what = tail_accessors_.empty() ? fmt::format("bufferViews {}", List(tail_views_))
                                                     : fmt::format("accessors {} (bufferViews {})", List(tail_accessors_),
                                                                   List(tail_views_));
    facts_->warnings.push_back(fmt::format("{}: {} lie past the declared length of {} but inside the GLB's BIN chunk "
                                           "({} bytes); read from the chunk, as three.js does",
                                           path_, what, buffers, glb_ ? glb_->bin.size() : 0));
  }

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
  Status ByteCount(const nlohmann::json& object, const char* field, const std::string& at, bool required,
                   std::uint64_t* out) const {
    const auto it = object.find(field);
    if (it == object.end()) return required ? Fail(at, fmt::format("expected {} (a byte count)", field)) : Status::Ok();
    // tinygltf reads only JSON's unsigned integers here (1e3, -1 and 2.0 fail there).
    if (!it->is_number_unsigned()) {
      return Fail(at + "." + field, "expected a byte count (a non-negative integer), found " + Kind(*it));
    }
    *out = it->get<std::uint64_t>();
    return Status::Ok();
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
  const GlbChunks* glb_;
  GltfJsonFacts* facts_;
  std::vector<std::uint64_t> declared_, available_;  // per buffer
  std::vector<bool> chunk_buffer_;
  std::vector<bool> view_in_tail_;                   // per bufferView
  std::vector<int> tail_views_, tail_accessors_;
};

bool InsideFolder(const std::string& folder, const std::string& real) {
  if (folder == "/") return !real.empty() && real[0] == '/';
  return real == folder || real.rfind(folder + "/", 0) == 0;
}

bool RealPath(const std::string& path, std::string* out) {
  char buffer[PATH_MAX];
  if (!::realpath(path.c_str(), buffer)) return false;
  *out = buffer;
  return true;
}

}  // namespace

Status SplitGlb(const std::string& path, std::string_view bytes, GlbChunks* out) {
  auto fail = [&](const std::string& what) { return Status::Error(fmt::format("{}: {}", path, what)); };
  *out = GlbChunks();
  if (bytes.size() < 12) return fail(fmt::format("{} bytes; a GLB starts with a 12-byte header", bytes.size()));
  if (bytes.substr(0, 4) != "glTF") return fail("expected the GLB magic 'glTF' at byte 0");
  const std::uint32_t version = ReadU32(bytes, 4);
  if (version != 2) return fail(fmt::format("GLB version {}; expected 2 (glTF 2.0)", version));
  const std::uint32_t length = ReadU32(bytes, 8);
  if (length > bytes.size()) {
    return fail(fmt::format("the GLB header says {} bytes; the file has only {}", length, bytes.size()));
  }
  if (length < 20) return fail(fmt::format("GLB length {}; expected a JSON chunk after the 12-byte header", length));
  const std::string_view glb = bytes.substr(0, length);
  if (glb.substr(16, 4) != "JSON") {
    return fail(fmt::format("the first chunk has type '{}'; expected 'JSON'", PrintableForMessage(glb.substr(16, 4))));
  }
  const std::uint64_t json_length = ReadU32(glb, 12);
  const std::uint64_t json_end = 20 + json_length;
  if (json_length == 0) return fail("the JSON chunk is empty");
  if (json_end > length) {
    return fail(fmt::format("JSON chunk length {} runs past the end of the GLB ({} bytes; at most {} fit)", json_length,
                            length, length - 20));
  }
  out->json = glb.substr(20, json_length);
  if (json_end == length) return Status::Ok();  // no BIN chunk
  if (json_end % 4 != 0) {
    return fail(fmt::format("JSON chunk length {} is not a multiple of 4: chunks end on a 4-byte boundary, so the "
                            "next chunk cannot start at byte {} (the JSON chunk length is wrong)", json_length,
                            json_end));
  }
  if (length - json_end < 8) {
    return fail(fmt::format("{} bytes after the JSON chunk; expected a BIN chunk header (8 bytes) or nothing",
                            length - json_end));
  }
  const std::uint64_t bin_length = ReadU32(glb, json_end);
  const std::string_view type = glb.substr(json_end + 4, 4);
  if (type != std::string_view("BIN\0", 4)) {
    return fail(fmt::format("the chunk at byte {} has type '{}'; expected 'BIN' (or no second chunk)", json_end,
                            PrintableForMessage(type)));
  }
  if (bin_length > length - json_end - 8) {
    return fail(fmt::format("BIN chunk length {} runs past the end of the GLB ({} bytes follow its header)", bin_length,
                            length - json_end - 8));
  }
  if (bin_length == 0 || bin_length % 4 != 0) {
    return fail(fmt::format("BIN chunk length {}; expected a positive multiple of 4", bin_length));
  }
  out->has_bin = true;
  out->bin = glb.substr(json_end + 8, bin_length);
  return Status::Ok();
}

Status CheckJsonDepth(const std::string& path, std::string_view json, int max_depth, std::size_t byte_base) {
  int depth = 0;
  bool in_string = false, escaped = false;
  for (std::size_t i = 0; i < json.size(); ++i) {
    const char c = json[i];
    if (in_string) {
      if (escaped) {
        escaped = false;
      } else if (c == '\\') {
        escaped = true;
      } else if (c == '"') {
        in_string = false;
      }
      continue;
    }
    if (c == '"') {
      in_string = true;
    } else if (c == '[' || c == '{') {
      if (++depth > max_depth) {
        return JsonError(path, json, i, byte_base,
                         fmt::format("JSON nested deeper than {} levels; expected at most {}", max_depth, max_depth));
      }
    } else if ((c == ']' || c == '}') && depth > 0) {
      --depth;
    }
  }
  return Status::Ok();
}

Status CheckGltfJson(const std::string& path, std::string_view json, const GlbChunks* glb, GltfJsonFacts* facts) {
  *facts = GltfJsonFacts();
  const std::size_t byte_base = glb ? 20 : 0;
  if (Status s = CheckJsonDepth(path, json, kMaxGltfJsonDepth, byte_base); !s) return s;
  nlohmann::json root;
  try {
    root = nlohmann::json::parse(json.begin(), json.end());
  } catch (const nlohmann::json::parse_error& e) {
    const std::size_t at = e.byte > 0 ? std::min<std::size_t>(e.byte - 1, json.size()) : 0;
    return JsonError(path, json, at, byte_base, "not valid JSON: " + ParseErrorWhat(e.what()));
  } catch (const nlohmann::json::exception& e) {
    // "number overflow parsing '1e999'" (out_of_range 406) gives no position: find the number.
    const std::string what = e.what();
    const std::size_t open = what.find('\''), close = what.rfind('\'');
    const std::string token = open < close ? what.substr(open + 1, close - open - 1) : "";
    const std::size_t at = token.empty() ? std::string_view::npos : json.find(token);
    const std::size_t prefix_end = what.find("] ");
    const std::string message =
        "not valid JSON: " + ParseErrorWhat(prefix_end == std::string::npos ? what : what.substr(prefix_end + 2)) +
        "; expected numbers a double can hold";
    if (at == std::string_view::npos) return Status::Error(fmt::format("{}: {}", path, message));
    return JsonError(path, json, at, byte_base, message);
  }
  if (!root.is_object()) return Status::Error(fmt::format("{}: expected a JSON object at the top level", path));
  return GltfJsonCheck(path, root, glb, facts).Run();
}

UriPlace ResolveInFolder(const std::string& folder, const std::string& relative_path, std::string* real_path) {
  std::string real_folder;
  if (!RealPath(folder, &real_folder)) return UriPlace::kMissing;
  std::string at = real_folder;
  for (const std::string& part : PathComponents(relative_path)) {
    std::string next = (at == "/" ? "" : at) + "/" + part;
    struct stat st {};
    // `at` is known to be inside: what lstat says is about the folder's own entries.
    if (::lstat(next.c_str(), &st) != 0) return UriPlace::kMissing;
    if (S_ISLNK(st.st_mode)) {
      std::string target;
      if (!RealPath(next, &target) || !InsideFolder(real_folder, target)) return UriPlace::kOutside;
      next = target;
    }
    at = next;
  }
  *real_path = at;
  return UriPlace::kInside;
}

}  // namespace bvhfit
