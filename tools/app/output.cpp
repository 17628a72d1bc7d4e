#include "tools/app/output.h"
#include "tools/app/output_assimp.h"

#include <algorithm>
#include <atomic>
#include <cctype>
#include <cerrno>
#include <cstring>
#include <functional>
#include <limits>
#include <map>
#include <memory>
#include <mutex>

#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <tiny_gltf.h>

#include "cfg/dsq.h"
#include "src/gltf_json.h"
#include "src/gltf_model.h"
#include "src/io.h"
#include "src/numeric.h"
#include "src/quat_io.h"
#include "src/rig_gltf.h"
#include "src/rig_measure.h"

namespace bvhfit::app {
namespace {

using Mat4 = Eigen::Matrix4d;

Mat4 ToMat4(const Transform& t) {
  Mat4 m = Mat4::Identity();
  m.block<3, 3>(0, 0) = t.rotation.toRotationMatrix();
  m.block<3, 1>(0, 3) = t.translation;
  return m;
}

// Frames to write at all: a count and a frame time (shared by both write paths).
Status CheckFrames(std::int64_t num_frames, double frame_time_s, const std::string& out_path) {
  if (num_frames < 1) return Status::Error(fmt::format("{}: the motion has no frames; nothing to write", out_path));
  if (!(frame_time_s > 0)) {
    return Status::Error(fmt::format("{}: frame time {} s; expected a positive frame time", out_path, frame_time_s));
  }
  return Status::Ok();
}

Status CheckMotion(const Rig& rig, const TargetMotion& motion, const std::string& out_path) {
  if (motion.num_nodes != rig.skeleton.size()) {
    return Status::Error(fmt::format("{}: the motion has {} nodes but the rig {} has {}", out_path, motion.num_nodes,
                                     rig.path, rig.skeleton.size()));
  }
  if (Status s = CheckFrames(motion.num_frames, motion.frame_time_s, out_path); !s) return s;
  if (motion.local.size() != static_cast<size_t>(motion.num_nodes) * static_cast<size_t>(motion.num_frames)) {
    return Status::Error(fmt::format("{}: the motion holds {} transforms for {} frames x {} nodes", out_path,
                                     motion.local.size(), motion.num_frames, motion.num_nodes));
  }
  return Status::Ok();
}

bool TranslationDiffers(const Vec3& a, const Vec3& b) { return (a - b).norm() > 1e-7 * (1.0 + b.norm()); }

// Nodes whose local translation the motion changes in some frame (the root translation
// carrier, detached nodes), plus the node the motion names as the carrier.
std::vector<bool> MovingNodes(const Rig& rig, const TargetMotion& motion) {
  const Skeleton& s = rig.skeleton;
  std::vector<bool> moving(s.size(), false);
  if (motion.translation_node >= 0 && motion.translation_node < s.size()) moving[motion.translation_node] = true;
  for (std::int64_t f = 0; f < motion.num_frames; ++f) {
    const Transform* frame = motion.Frame(f);
    for (int j = 0; j < s.size(); ++j) {
      if (!moving[j] && TranslationDiffers(frame[j].translation, s.rest_local[j].translation)) moving[j] = true;
    }
  }
  return moving;
}

std::string BvhName(const std::string& name, int index) {
  if (name.empty()) return fmt::format("node_{}", index);
  std::string out = name;
  for (char& c : out) {
    if (std::isspace(static_cast<unsigned char>(c)) || c == '{' || c == '}') c = '_';
  }
  return out;
}

// --- glTF ---------------------------------------------------------------------------

void Decompose(const Mat4& m, Vec3* t, Quat* r, Vec3* s) {
  *t = m.block<3, 1>(0, 3);
  const Mat3 linear = m.block<3, 3>(0, 0);
  const Mat3 rotation = NearestRotation(linear);
  *r = Quat(rotation).normalized();
  *s = (rotation.transpose() * linear).diagonal();
}

// Whether the scale Decompose finds in `linear` differs from `reference` by more than
// 1e-6 on some axis, decided from a bound when the bound settles it, so the common
// rigid case pays no SVD per frame. That scale is diag(P), P = V S V^T the polar factor
// (det > 0), so |s_k - 1| <= max_i |sigma_i - 1| = |sigma_i^2 - 1| / (sigma_i + 1), and
// sigma_i^2 - 1 are the eigenvalues of E = L^T L - I, at most its largest absolute row
// sum; with that sum under 0.01, sigma_i + 1 > 1.99, so |s_k - 1| <= 0.51 * sum.
bool ScaleDiffers(const Mat3& linear, const Vec3& reference) {
  constexpr double kTolerance = 1e-6;  // the writer's "scale differs" threshold
  if (linear.determinant() > 0) {
    const double row_sum = (linear.transpose() * linear - Mat3::Identity()).cwiseAbs().rowwise().sum().maxCoeff();
    if (row_sum < 0.01) {
      const double bound = 0.51 * row_sum + 1e-12;  // + rounding of the SVD's own answer
      const Vec3 off = (reference - Vec3::Ones()).cwiseAbs();
      if ((off.array() + bound).maxCoeff() < kTolerance) return false;
      if ((off.array() - bound).maxCoeff() > kTolerance) return true;
    }
  }
  const Mat3 rotation = NearestRotation(linear);
  return ((rotation.transpose() * linear).diagonal() - reference).cwiseAbs().maxCoeff() > kTolerance;
}

Vec3 StaticTranslation(const tinygltf::Node& node) {
  return node.translation.size() == 3 ? Vec3(node.translation[0], node.translation[1], node.translation[2]) : Vec3::Zero();
}
Vec3 StaticScale(const tinygltf::Node& node) {
  return node.scale.size() == 3 ? Vec3(node.scale[0], node.scale[1], node.scale[2]) : Vec3::Ones();
}

// glTF forbids animating a node that has `matrix`: give it the same transform as TRS.
void MatrixToTrs(tinygltf::Node* node) {
  if (node->matrix.size() != 16) return;
  Vec3 t, s;
  Quat r;
  Decompose(GltfNodeLocalMatrix(*node), &t, &r, &s);
  node->matrix.clear();
  node->translation = {t.x(), t.y(), t.z()};
  const auto xyzw = QuatToXyzw(r);
  node->rotation.assign(xyzw.begin(), xyzw.end());
  node->scale = {s.x(), s.y(), s.z()};
}

// Frame f of the motion (parent_from_joint per target node), made when asked, so the
// glTF writer can take two passes over a long clip without holding it.
using TargetFrames = std::function<void(std::int64_t frame, std::vector<Transform>* local)>;

// Each node's glTF local matrix at one frame: A_parent^-1 * A_node, A = world * K.
// Each parent's inverse is made once per frame, not once per child (the same inverse).
class GltfNodeMatrices {
 public:
  GltfNodeMatrices(const Skeleton& skeleton, const std::vector<Mat4>& residual)
      : skel_(skeleton), residual_(residual), desired_(residual.size()), desired_inverse_(residual.size()),
        is_parent_(residual.size(), 0) {
    for (int j = 0; j < skel_.size(); ++j) {
      if (skel_.parents[j] != kNoParent) is_parent_[skel_.parents[j]] = 1;
    }
  }
  void SetFrame(const std::vector<Transform>& local) {
    LocalToWorld(skel_, local, &world_);
    for (size_t j = 0; j < desired_.size(); ++j) {
      desired_[j] = ToMat4(world_[j]) * residual_[j];
      if (is_parent_[j]) desired_inverse_[j] = desired_[j].inverse();
    }
  }
  Mat4 NodeLocal(int j) const {
    const int p = skel_.parents[j];
    return p == kNoParent ? desired_[j] : Mat4(desired_inverse_[p] * desired_[j]);
  }

 private:
  const Skeleton& skel_;
  const std::vector<Mat4>& residual_;
  std::vector<Transform> world_;
  std::vector<Mat4> desired_, desired_inverse_;
  std::vector<char> is_parent_;
};

// Where one animated node's floats go in buffer 0 (kNone: that channel is not written).
struct GltfNodeChannels {
  static constexpr size_t kNone = static_cast<size_t>(-1);
  int joint = -1;
  size_t rotation = kNone, translation = kNone, scale = kNone;
};

// Stores `v` as a float32 at `at`, or says it does not fit.
bool PutFloat(double v, unsigned char* at) {
  if (!FitsFloat32(v)) return false;
  const float f = static_cast<float>(v);
  std::memcpy(at, &f, sizeof f);
  return true;
}

// What one animation adds to the rig's glTF: bufferViews and accessors appended after the
// rig's own (their indices follow them), the animation, the nodes it animates that had a
// `matrix` (they become TRS), and the bytes appended to buffer 0 after the rig's.
struct GltfAdditions {
  std::vector<tinygltf::BufferView> buffer_views;
  std::vector<tinygltf::Accessor> accessors;
  tinygltf::Animation animation;
  std::vector<int> trs_nodes;  // ascending
  size_t rig_bytes = 0;        // buffer 0's size in the rig; `bytes` go after it
  std::vector<unsigned char> bytes;  // padding to 4, key times, then the channels' floats
};

// The plain way: a copy of the rig's model with the additions, written by
// SaveGltfModelInPlace (tinygltf serialises the whole model).
Status SaveGltfWithAdditions(const tinygltf::Model& rig_model, const GltfAdditions& add, const std::string& out_path,
                             bool sync) {
  tinygltf::Model model = rig_model;
  for (int node : add.trs_nodes) MatrixToTrs(&model.nodes[static_cast<size_t>(node)]);
  model.bufferViews.insert(model.bufferViews.end(), add.buffer_views.begin(), add.buffer_views.end());
  model.accessors.insert(model.accessors.end(), add.accessors.begin(), add.accessors.end());
  model.animations.push_back(add.animation);
  if (model.buffers.empty()) model.buffers.emplace_back();
  std::vector<unsigned char>& data = model.buffers[0].data;
  data.resize(add.rig_bytes);
  data.insert(data.end(), add.bytes.begin(), add.bytes.end());
  return SaveGltfModelInPlace(&model, out_path, sync);
}

// GlbJsonText's JSON of `model`, parsed.
bool TinygltfGlbJson(const tinygltf::Model& model, nlohmann::json* out) {
  std::string text;
  if (!GlbJsonText(model, &text).ok()) return false;
  *out = nlohmann::json::parse(text, nullptr, false);
  return out->is_object();
}

// The JSON of a rig's .glb outputs apart from what each animation adds, made once: tinygltf
// writes the rig's model (with the animated matrix nodes as TRS) and each top-level member's
// value is kept as its text. An output's JSON is then those texts with the new
// bufferViews, accessors and animation appended to their arrays and buffer 0's byteLength
// set: the text nlohmann's dump of the whole model gives (its members sorted by key, every
// value dumped on its own), which is SaveGltfModelInPlace's JSON chunk, made without
// copying or serialising the rig again. Only rigs whose images all live in buffer views
// (tinygltf then writes no image data) take it.
struct GlbRigJson {
  std::shared_ptr<const tinygltf::Model> rig;  // the model it was made from (kept alive: it is the key)
  std::vector<int> trs_nodes;
  std::map<std::string, std::string> members;  // key -> compact value text; never "buffers"
  nlohmann::json buffers;                      // the "buffers" array
};

bool GlbTemplateApplies(const tinygltf::Model& model) {
  for (const tinygltf::Image& image : model.images) {
    if (image.bufferView < 0 || !image.uri.empty()) return false;
  }
  return true;
}

Status MakeGlbRigJson(const std::shared_ptr<const tinygltf::Model>& rig, const std::vector<int>& trs_nodes,
                      GlbRigJson* out) {
  tinygltf::Model model = *rig;
  for (int node : trs_nodes) MatrixToTrs(&model.nodes[static_cast<size_t>(node)]);
  if (model.buffers.empty()) model.buffers.emplace_back();
  nlohmann::json root;
  if (!TinygltfGlbJson(model, &root) || !root.contains("buffers") || !root["buffers"].is_array() ||
      root["buffers"].empty() || !root["buffers"][0].is_object()) {
    return Status::Error("tinygltf could not serialise the rig");
  }
  out->rig = rig;
  out->trs_nodes = trs_nodes;
  out->members.clear();
  for (auto it = root.begin(); it != root.end(); ++it) {
    if (it.key() == "buffers") continue;
    out->members[it.key()] = it.value().dump();
  }
  for (const char* key : {"accessors", "animations", "bufferViews"}) out->members.emplace(key, "[]");
  out->buffers = std::move(root["buffers"]);
  return Status::Ok();
}

std::atomic<std::int64_t> glb_rig_jsons_made{0};

// The GlbRigJson of (rig model, animated matrix nodes), made once per process and kept for
// the few most recent ones (a batch writes every clip onto the same rig).
std::shared_ptr<const GlbRigJson> CachedGlbRigJson(const std::shared_ptr<const tinygltf::Model>& rig,
                                                   const std::vector<int>& trs_nodes, Status* status) {
  static std::mutex mutex;
  static std::vector<std::shared_ptr<const GlbRigJson>> cache;  // most recent last
  constexpr size_t kKept = 4;
  {
    std::lock_guard<std::mutex> lock(mutex);
    for (const auto& entry : cache) {
      if (entry->rig == rig && entry->trs_nodes == trs_nodes) return entry;
    }
  }
  auto made = std::make_shared<GlbRigJson>();
  *status = MakeGlbRigJson(rig, trs_nodes, made.get());
  if (!*status) return nullptr;
  ++glb_rig_jsons_made;
  std::lock_guard<std::mutex> lock(mutex);
  cache.push_back(made);
  if (cache.size() > kKept) cache.erase(cache.begin());
  return made;
}

// The values of `array` (a JSON array's compact text) followed by `more` (compact texts).
void AppendToArray(const std::string& array, const std::vector<std::string>& more, std::string* out) {
  out->append(array, 0, array.size() - 1);
  bool first = array == "[]";
  for (const std::string& m : more) {
    if (!first) *out += ',';
    *out += m;
    first = false;
  }
  *out += ']';
}

// SaveGltfWithAdditions's .glb, byte for byte, from the rig's cached JSON: only the
// additions are serialised (by tinygltf, in a model holding nothing else), and the BIN
// chunk is written from the rig's buffer 0 and the added bytes where they are.
Status SaveGlbFromRigJson(const GlbRigJson& rig_json, const GltfAdditions& add, const std::string& out_path, bool sync) {
  tinygltf::Model additions;
  additions.bufferViews = add.buffer_views;
  additions.accessors = add.accessors;
  additions.animations.push_back(add.animation);
  nlohmann::json added;
  if (!TinygltfGlbJson(additions, &added)) return Status::Error(fmt::format("{}: tinygltf could not serialise the animation", out_path));
  auto dumps = [&](const char* key) {
    std::vector<std::string> texts;
    if (added.contains(key)) {
      for (const nlohmann::json& v : added[key]) texts.push_back(v.dump());
    }
    return texts;
  };
  const std::map<std::string, std::vector<std::string>> appended = {
      {"accessors", dumps("accessors")}, {"animations", dumps("animations")}, {"bufferViews", dumps("bufferViews")}};
  const size_t data_size = add.rig_bytes + add.bytes.size();
  nlohmann::json buffers = rig_json.buffers;
  buffers[0]["byteLength"] = data_size;
  std::map<std::string, std::string> members = rig_json.members;  // sorted as nlohmann sorts keys
  std::string json = "{";
  bool first = true;
  auto put_member = [&](const std::string& key, const std::string& value_text) {
    if (!first) json += ',';
    first = false;
    json += nlohmann::json(key).dump();
    json += ':';
    json += value_text;
  };
  members.emplace("buffers", "");
  for (const auto& [key, text] : members) {
    if (key == "buffers") {
      put_member(key, buffers.dump());
    } else if (auto it = appended.find(key); it != appended.end()) {
      std::string value;
      AppendToArray(text, it->second, &value);
      put_member(key, value);
    } else {
      put_member(key, text);
    }
  }
  json += '}';
  // The container as SaveGltfModelInPlace lays it out.
  const std::uint64_t json_padded = (json.size() + 3) / 4 * 4;
  const std::uint64_t bin_padded = (static_cast<std::uint64_t>(data_size) + 3) / 4 * 4;
  const std::uint64_t total = 12 + 8 + json_padded + (data_size == 0 ? 0 : 8 + bin_padded);
  if (total > 0xFFFFFFFFull) {
    return Status::Error(fmt::format("{}: the GLB would be {} bytes; a GLB holds at most 4294967295 (its length is "
                                     "32 bits); write a shorter clip or .bvh",
                                     out_path, total));
  }
  auto put_u32 = [](std::uint64_t v, unsigned char* at) {
    for (int i = 0; i < 4; ++i) at[i] = static_cast<unsigned char>((v >> (8 * i)) & 0xff);
  };
  unsigned char header[28];
  std::memcpy(header, "glTF", 4);
  put_u32(2, header + 4);
  put_u32(total, header + 8);
  put_u32(json_padded, header + 12);
  put_u32(0x4E4F534A, header + 16);  // "JSON"
  json.append(json_padded - json.size(), ' ');
  put_u32(bin_padded, header + 20);
  put_u32(0x004E4942, header + 24);  // "BIN\0"
  const unsigned char zeros[4] = {0, 0, 0, 0};
  const std::vector<unsigned char> no_bytes;
  const tinygltf::Model& rig = *rig_json.rig;
  const std::vector<unsigned char>& rig_data = rig.buffers.empty() ? no_bytes : rig.buffers[0].data;
  AtomicFile file;
  if (Status s = file.Open(out_path); !s) return s;
  file.set_sync(sync);
  std::FILE* out = file.stream();
  bool ok = std::fwrite(header, 1, 20, out) == 20 && std::fwrite(json.data(), 1, json.size(), out) == json.size();
  if (ok && data_size > 0) {
    ok = std::fwrite(header + 20, 1, 8, out) == 8 &&
         std::fwrite(rig_data.data(), 1, add.rig_bytes, out) == add.rig_bytes &&
         std::fwrite(add.bytes.data(), 1, add.bytes.size(), out) == add.bytes.size() &&
         std::fwrite(zeros, 1, bin_padded - data_size, out) == bin_padded - data_size;
  }
  if (!ok) return Status::Error(fmt::format("{}: write failed: {}", out_path, std::strerror(errno)));
  return file.Commit();
}

// The rig's file with one more animation, made in two passes over the frames: the
// first finds which nodes and channels move (so every accessor's place in buffer 0 is
// known), the second puts each frame's floats straight into the bytes that follow the
// rig's buffer 0. Nothing else holds the motion. A .glb is then written from the rig's
// cached JSON and buffer (SaveGlbFromRigJson; `reuse_rig_json` false: from a copy of the
// rig's model, SaveGltfWithAdditions, the same bytes), a .gltf from the copy.
// `frames_held`: `frames` hands over frames kept in memory (a TargetMotion), so pass 2 asks
// for them again instead of keeping a copy of pass 1's.
Status WriteGltf(const std::string& out_path, const Rig& rig, std::int64_t num_frames, double frame_time_s,
                 const TargetFrames& frames, const std::string& animation_name, bool sync, bool reuse_rig_json,
                 bool frames_held) {
  if (rig.format != "gltf") {
    return Status::Error(fmt::format("{}: glTF output needs a glTF target (it adds the animation to that file); the "
                                     "target {} is {}", out_path, rig.path, rig.format));
  }
  // Key times are float32 and must increase: a frame time too small for the clip's
  // length collapses neighbouring keys, a huge one overflows.
  float previous_time = 0.0f;
  for (std::int64_t f = 0; f < num_frames; ++f) {
    const double t = static_cast<double>(f) * frame_time_s;
    if (!FitsFloat32(t) || (f > 0 && !(static_cast<float>(t) > previous_time))) {
      return Status::Error(fmt::format("{}: frame {}: key time {:g} s (frame time {:g} s) {}; glTF needs key times "
                                       "that increase in float32", out_path, f, t, frame_time_s,
                                       FitsFloat32(t) ? "equals the previous key in float32" : "does not fit float32"));
    }
    previous_time = static_cast<float>(t);
  }
  // The rig as loaded for its skeleton (src/gltf_model.h: parsed once per process).
  std::shared_ptr<const tinygltf::Model> rig_model;
  if (Status s = LoadGltfModelShared(rig.path, &rig_model); !s) return s;
  const tinygltf::Model& model = *rig_model;
  const Skeleton& skel = rig.skeleton;
  const int n = skel.size();
  for (int j = 0; j < n; ++j) {
    if (rig.gltf_node[j] < 0 || rig.gltf_node[j] >= static_cast<int>(model.nodes.size())) {
      return Status::Error(fmt::format("{}: {} changed since it was loaded (node {} is gone)", out_path, rig.path, rig.gltf_node[j]));
    }
  }

  // K: the rest scale/shear that the rigid skeleton dropped, in each node's own frame.
  const std::vector<Transform> rest_world = RestWorld(skel);
  std::vector<Mat4> residual(n);
  for (int j = 0; j < n; ++j) residual[j] = ToMat4(rest_world[j]).inverse() * rig.gltf_rest_world_matrix[j];
  // Each node's TRS where the animation leaves it alone (a matrix node's as MatrixToTrs gives it).
  std::vector<Vec3> static_t(n), static_s(n);
  for (int j = 0; j < n; ++j) {
    const tinygltf::Node& node = model.nodes[rig.gltf_node[j]];
    if (node.matrix.size() == 16) {
      Quat r;
      Decompose(GltfNodeLocalMatrix(node), &static_t[j], &r, &static_s[j]);
    } else {
      static_t[j] = StaticTranslation(node);
      static_s[j] = StaticScale(node);
    }
  }

  // Pass 1: animated nodes (skin joints, and any node the motion moves), and which of
  // them translate or scale away from their static TRS.
  std::vector<char> animated(n), moves(n, 0), scales_differ(n, 0);
  for (int j = 0; j < n; ++j) animated[j] = rig.is_skin_joint[j];
  GltfNodeMatrices matrices(skel, residual);
  std::vector<Transform> local;
  // A clip of ordinary length keeps pass 1's frames for pass 2 (the second apply costs
  // more than this memory); a long one makes them again, so memory stays the buffer's.
  constexpr size_t kFrameCacheBytes = size_t{64} << 20;
  const bool cache_frames = !frames_held && static_cast<double>(num_frames) * n * sizeof(Transform) <=
                                                static_cast<double>(kFrameCacheBytes);
  std::vector<Transform> cached;
  if (cache_frames) cached.reserve(static_cast<size_t>(num_frames) * static_cast<size_t>(n));
  for (std::int64_t f = 0; f < num_frames; ++f) {
    frames(f, &local);
    if (cache_frames) cached.insert(cached.end(), local.begin(), local.end());
    for (int j = 0; j < n; ++j) {
      if (animated[j]) continue;
      animated[j] = AngleBetween(local[j].rotation, skel.rest_local[j].rotation) > 1e-9 ||
                    TranslationDiffers(local[j].translation, skel.rest_local[j].translation);
    }
    matrices.SetFrame(local);
    for (int j = 0; j < n; ++j) {
      if (moves[j] && scales_differ[j]) continue;
      const Mat4 m = matrices.NodeLocal(j);
      if (!moves[j]) moves[j] = TranslationDiffers(m.block<3, 1>(0, 3), static_t[j]);
      if (!scales_differ[j]) scales_differ[j] = ScaleDiffers(m.block<3, 3>(0, 0), static_s[j]);
    }
  }

  // Layout of buffer 0: the rig's bytes, padding to 4, key times, then per animated node
  // its rotation, translation and scale keys (each a multiple of 4 bytes). Offsets are
  // in buffer 0; `add.bytes` holds what follows the rig's bytes.
  GltfAdditions add;
  add.rig_bytes = model.buffers.empty() ? 0 : model.buffers[0].data.size();
  const size_t count = static_cast<size_t>(num_frames);
  size_t end = (add.rig_bytes + 3) / 4 * 4;
  const size_t times_at = end;
  end += count * sizeof(float);
  std::vector<GltfNodeChannels> nodes;
  for (int j = 0; j < n; ++j) {
    if (!animated[j]) continue;
    GltfNodeChannels c;
    c.joint = j;
    c.rotation = end;
    end += count * 4 * sizeof(float);
    if (moves[j]) c.translation = end, end += count * 3 * sizeof(float);
    if (scales_differ[j]) c.scale = end, end += count * 3 * sizeof(float);
    nodes.push_back(c);
  }
  constexpr size_t kMaxBuffer = 0xFFFFFFFFu;  // a GLB's 32-bit length; also bounds the .gltf's data URI
  if (end > kMaxBuffer) {
    return Status::Error(fmt::format("{}: the animation needs {} bytes ({} frames x {} animated nodes); glTF output "
                                     "holds at most {} (the GLB's 32-bit length); write a shorter clip or .bvh",
                                     out_path, end, num_frames, nodes.size(), kMaxBuffer));
  }
  add.bytes.assign(end - add.rig_bytes, 0);
  unsigned char* const data = add.bytes.data() - add.rig_bytes;  // data + offset in buffer 0

  // Pass 2: the floats, frame by frame, into their places.
  std::vector<Quat> previous(n, Quat::Identity());
  for (std::int64_t f = 0; f < num_frames; ++f) {
    if (cache_frames) {
      local.assign(cached.begin() + f * n, cached.begin() + (f + 1) * n);
    } else {
      frames(f, &local);
    }
    matrices.SetFrame(local);
    const size_t frame = static_cast<size_t>(f);
    PutFloat(static_cast<double>(f) * frame_time_s, data + times_at + frame * sizeof(float));
    for (const GltfNodeChannels& c : nodes) {
      const int j = c.joint;
      Vec3 t, s;
      Quat r;
      Decompose(matrices.NodeLocal(j), &t, &r, &s);
      if (f > 0 && previous[j].dot(r) < 0) r.coeffs() *= -1;  // shortest LINEAR path
      previous[j] = r;
      const auto xyzw = QuatToXyzw(r.normalized());
      bool fits = true;
      for (int k = 0; k < 4; ++k) fits = PutFloat(xyzw[k], data + c.rotation + (frame * 4 + k) * sizeof(float)) && fits;
      const char* what = "rotation";
      const Vec3* bad = nullptr;
      if (fits && c.translation != GltfNodeChannels::kNone) {
        for (int k = 0; k < 3; ++k) fits = PutFloat(t[k], data + c.translation + (frame * 3 + k) * sizeof(float)) && fits;
        if (!fits) what = "translation", bad = &t;
      }
      if (fits && c.scale != GltfNodeChannels::kNone) {
        for (int k = 0; k < 3; ++k) fits = PutFloat(s[k], data + c.scale + (frame * 3 + k) * sizeof(float)) && fits;
        if (!fits) what = "scale", bad = &s;
      }
      if (!fits) {
        return Status::Error(fmt::format(
            "{}: node {} ('{}') at frame {}: its {} {} does not fit glTF's float32 (magnitude at most {:g}); expected "
            "the source's positions times the scale within that range", out_path, j, skel.names[j], f, what,
            bad ? fmt::format("({:g}, {:g}, {:g})", bad->x(), bad->y(), bad->z())
                : fmt::format("({:g}, {:g}, {:g}, {:g})", xyzw[0], xyzw[1], xyzw[2], xyzw[3]),
            static_cast<double>(std::numeric_limits<float>::max())));
      }
    }
  }

  // Accessors, samplers and channels in the order of buffer 0, numbered after the rig's.
  auto add_accessor = [&](size_t byte_offset, size_t byte_length, int type, std::vector<double> min_values,
                          std::vector<double> max_values) {
    tinygltf::BufferView view;
    view.buffer = 0;
    view.byteOffset = byte_offset;
    view.byteLength = byte_length;
    add.buffer_views.push_back(view);
    tinygltf::Accessor accessor;
    accessor.bufferView = static_cast<int>(model.bufferViews.size() + add.buffer_views.size()) - 1;
    accessor.byteOffset = 0;
    accessor.componentType = TINYGLTF_COMPONENT_TYPE_FLOAT;
    accessor.count = count;
    accessor.type = type;
    accessor.minValues = std::move(min_values);
    accessor.maxValues = std::move(max_values);
    add.accessors.push_back(accessor);
    return static_cast<int>(model.accessors.size() + add.accessors.size()) - 1;
  };
  float first_time = 0.0f, last_time = 0.0f;
  std::memcpy(&first_time, data + times_at, sizeof(float));
  std::memcpy(&last_time, data + times_at + (count - 1) * sizeof(float), sizeof(float));
  const int time_accessor = add_accessor(times_at, count * sizeof(float), TINYGLTF_TYPE_SCALAR, {first_time}, {last_time});
  tinygltf::Animation& animation = add.animation;
  animation.name = animation_name;
  auto add_channel = [&](int node, const char* path, size_t byte_offset, int components) {
    tinygltf::AnimationSampler sampler;
    sampler.input = time_accessor;
    sampler.output = add_accessor(byte_offset, count * components * sizeof(float),
                                  components == 4 ? TINYGLTF_TYPE_VEC4 : TINYGLTF_TYPE_VEC3, {}, {});
    sampler.interpolation = "LINEAR";
    animation.samplers.push_back(sampler);
    tinygltf::AnimationChannel channel;
    channel.sampler = static_cast<int>(animation.samplers.size()) - 1;
    channel.target_node = node;
    channel.target_path = path;
    animation.channels.push_back(channel);
  };
  for (const GltfNodeChannels& c : nodes) {
    const int node = rig.gltf_node[c.joint];
    if (model.nodes[node].matrix.size() == 16) add.trs_nodes.push_back(node);
    add_channel(node, "rotation", c.rotation, 4);
    if (c.translation != GltfNodeChannels::kNone) add_channel(node, "translation", c.translation, 3);
    if (c.scale != GltfNodeChannels::kNone) add_channel(node, "scale", c.scale, 3);
  }
  std::sort(add.trs_nodes.begin(), add.trs_nodes.end());
  add.trs_nodes.erase(std::unique(add.trs_nodes.begin(), add.trs_nodes.end()), add.trs_nodes.end());
  if (reuse_rig_json && IsGlbPath(out_path) && GlbTemplateApplies(model)) {
    Status made;
    if (std::shared_ptr<const GlbRigJson> rig_json = CachedGlbRigJson(rig_model, add.trs_nodes, &made)) {
      return SaveGlbFromRigJson(*rig_json, add, out_path, sync);
    }
    return Status::Error(fmt::format("{}: {}", out_path, made.message()));
  }
  return SaveGltfWithAdditions(model, add, out_path, sync);
}

}  // namespace

std::int64_t GlbRigJsonsMade() { return glb_rig_jsons_made.load(); }

void PrepareGlbOutput(const Rig& rig) {
  if (rig.format != "gltf") return;
  std::shared_ptr<const tinygltf::Model> rig_model;
  if (!LoadGltfModelShared(rig.path, &rig_model) || !GlbTemplateApplies(*rig_model)) return;
  for (int node : rig.gltf_node) {
    if (node < 0 || node >= static_cast<int>(rig_model->nodes.size())) return;
    if (rig_model->nodes[static_cast<size_t>(node)].matrix.size() == 16) return;
  }
  Status unused;
  CachedGlbRigJson(rig_model, {}, &unused);
}

Vec3 ZxyEulerDeg(const Mat3& r) {
  // R = Rz(z) Rx(x) Ry(y): R(2,1) = sin x, R(2,0) = -cos x sin y, R(2,2) = cos x cos y,
  // R(0,1) = -sin z cos x, R(1,1) = cos z cos x.
  const double x = std::asin(std::clamp(r(2, 1), -1.0, 1.0));
  double y, z;
  if (std::abs(std::cos(x)) > 1e-12) {
    y = std::atan2(-r(2, 0), r(2, 2));
    z = std::atan2(-r(0, 1), r(1, 1));
  } else {  // gimbal lock: put everything in z, y = 0
    y = 0.0;
    z = std::atan2(r(1, 0), r(0, 0));
  }
  return Vec3(RadToDeg(z), RadToDeg(x), RadToDeg(y));
}

Vec3 ZxyEulerDegOfUnitQuat(const Quat& q) {
  // The entries of Eigen's QuaternionBase::toRotationMatrix with its temporaries, so that
  // every entry is the same double.
  const double tx = 2.0 * q.x(), ty = 2.0 * q.y(), tz = 2.0 * q.z();
  const double twx = tx * q.w(), twy = ty * q.w(), twz = tz * q.w();
  const double txx = tx * q.x(), txy = ty * q.x(), txz = tz * q.x();
  const double tyy = ty * q.y(), tyz = tz * q.y(), tzz = tz * q.z();
  const double sin_x = std::clamp(tyz + twx, -1.0, 1.0);  // R(2,1)
  const double x = std::asin(sin_x);
  double y, z;
  if (std::abs(sin_x) < 1.0) {
    y = std::atan2(-(txz - twy), 1.0 - (txx + tyy));  // -R(2,0), R(2,2)
    z = std::atan2(-(txy - twz), 1.0 - (txx + tzz));  // -R(0,1), R(1,1)
  } else {  // gimbal lock (or NaN): as ZxyEulerDeg
    y = 0.0;
    z = std::atan2(txy + twz, 1.0 - (tyy + tzz));  // R(1,0), R(0,0)
  }
  return Vec3(RadToDeg(z), RadToDeg(x), RadToDeg(y));
}

namespace {

// The BVH written for a rig (output.h): which rig node each BVH joint is, its BVH parent,
// and which non-root joints get position channels.
struct BvhLayout {
  std::vector<int> node;     // BVH joint -> rig node
  std::vector<int> parent;   // BVH joint -> BVH parent joint, kNoParent for the root
  std::vector<bool> moves;   // non-root joints with position channels
};

bool IsAncestorOrSelf(const Skeleton& s, int ancestor, int joint) {
  for (int a = joint; a != kNoParent; a = s.parents[a]) {
    if (a == ancestor) return true;
  }
  return false;
}

// The BVH root: glTF rigs start at the hips side (FindPelvis), so containers above it
// (Armature, Z_UP, RobotExpressive's floor-level Bone) are folded into the root's world
// channels instead of being drawn as a bone from the floor; BVH rigs keep their own root.
int BvhRootNode(const Rig& rig) { return rig.format == "gltf" || rig.format == "assimp" ? FindPelvis(rig.skeleton) : 0; }

// `moving`: rig nodes whose translation the motion changes (the root translation carrier,
// detached nodes). Nodes outside the root's subtree (IK targets and poles under a dropped
// container) become children of the root; they and every moving node inside get position
// channels, because a fixed OFFSET would keep them at their rest place relative to their
// BVH parent.
BvhLayout MakeBvhLayout(const Rig& rig, const std::vector<bool>& moving) {
  const Skeleton& s = rig.skeleton;
  const int root = BvhRootNode(rig);
  std::vector<int> bvh_of(s.size(), -1);
  BvhLayout layout;
  auto add = [&](int node, int bvh_parent, bool moves) {
    bvh_of[node] = static_cast<int>(layout.node.size());
    layout.node.push_back(node);
    layout.parent.push_back(bvh_parent);
    layout.moves.push_back(moves);
  };
  for (int j = root; j < s.size(); ++j) {  // depth-first: the subtree follows its root
    if (!IsAncestorOrSelf(s, root, j)) break;
    add(j, j == root ? kNoParent : bvh_of[s.parents[j]], j != root && moving[j]);
  }
  for (int j = 0; j < s.size(); ++j) {
    if (bvh_of[j] >= 0 || IsAncestorOrSelf(s, j, root)) continue;
    const int p = s.parents[j];
    const bool top = p == kNoParent || bvh_of[p] < 0;
    add(j, top ? 0 : bvh_of[p], top || moving[j]);
  }
  return layout;
}

// The hierarchy of the BVH written for `rig` (see output.h); no values.
Status RigBvhHeader(const Rig& rig, const BvhLayout& layout, double frame_time_s, std::int64_t num_frames,
                    RawBvh* out) {
  const Skeleton& skel = rig.skeleton;
  const std::vector<Transform> rest_world = RestWorld(skel);
  const double helper_length = 0.5 * MedianSegmentLength(skel, rest_world);
  std::vector<bool> has_children(layout.node.size(), false);
  for (size_t i = 1; i < layout.node.size(); ++i) has_children[layout.parent[i]] = true;
  RawBvh bvh;
  bvh.frame_time_s = frame_time_s;
  bvh.position_mode = PositionMode::kReplace;
  int column = 0;
  for (size_t i = 0; i < layout.node.size(); ++i) {
    const int j = layout.node[i];
    BvhJoint joint;
    joint.name = BvhName(skel.names[j], j);
    joint.parent = layout.parent[i];
    // Joints with position channels get OFFSET 0 0 0: three.js's BVHLoader adds the
    // channels to the OFFSET, Blender and Assimp replace the OFFSET with them; with a zero
    // OFFSET both readings are the same place.
    joint.offset = i == 0 || layout.moves[i]
                       ? Vec3::Zero()
                       : Vec3(rest_world[j].translation - rest_world[layout.node[layout.parent[i]]].translation);
    if (i == 0 || layout.moves[i]) {
      joint.channels = {BvhChannel::kXposition, BvhChannel::kYposition, BvhChannel::kZposition,
                        BvhChannel::kZrotation, BvhChannel::kXrotation, BvhChannel::kYrotation};
    } else {
      joint.channels = {BvhChannel::kZrotation, BvhChannel::kXrotation, BvhChannel::kYrotation};
    }
    joint.first_column = column;
    column += static_cast<int>(joint.channels.size());
    if (j < static_cast<int>(skel.end_sites.size())) {
      for (const Vec3& e : skel.end_sites[j]) joint.end_sites.push_back(rest_world[j].rotation * e);
    }
    if (joint.end_sites.empty() && !has_children[i]) {
      // The bone's real length (Blender draws a zero-length End Site as a warning): a
      // helper that moves on its own (IK target, pole) gets a short stub along its +Y.
      const Vec3 tail = layout.moves[i] ? Vec3(rest_world[j].Apply(Vec3(0, helper_length, 0)))
                                        : LeafBoneTail(skel, rest_world, j);
      joint.end_sites.push_back(tail - rest_world[j].translation);
    }
    bvh.joints.push_back(std::move(joint));
  }
  bvh.num_columns = column;
  bvh.num_frames = num_frames;
  *out = std::move(bvh);
  return Status::Ok();
}

// One frame of the rig (parent_from_joint per node) as that header's channel values: per
// BVH joint its positions (root and moving joints, in the BVH parent's frame) then Z X Y
// degrees. Rotation channels hold G_parent^-1 * G_joint, G = world_rotation(frame) *
// rest_world_rotation^-1: the identity, written 0 0 0 without an Euler extraction, when
// the BVH parent is the rig parent and the node's local rotation is its rest rotation
// (unmapped nodes: a third of a humanoid rig's channels).
class BvhRowMaker {
 public:
  BvhRowMaker(const Skeleton& skeleton, BvhLayout layout)
      : skel_(skeleton), layout_(std::move(layout)), rest_world_(RestWorld(skeleton)), moved_(skeleton.size()) {
    under_rig_parent_.assign(layout_.node.size(), false);
    for (size_t i = 1; i < layout_.node.size(); ++i) {
      under_rig_parent_[i] = layout_.node[layout_.parent[i]] == skel_.parents[layout_.node[i]];
    }
  }
  // `local`: skeleton.size() parent_from_joint transforms.
  void Row(const Transform* local, double* row) {
    LocalToWorld(skel_, local, &world_);
    // Only the BVH's joints (each one's parent is one of them too) are read below.
    for (const int j : layout_.node) {
      moved_[j] = (world_[j].rotation * rest_world_[j].rotation.conjugate()).normalized();
    }
    double* out = row;
    for (size_t i = 0; i < layout_.node.size(); ++i) {
      const int j = layout_.node[i];
      const int p = i == 0 ? -1 : layout_.node[layout_.parent[i]];
      if (i == 0) {
        for (int k = 0; k < 3; ++k) *out++ = world_[j].translation[k];
      } else if (layout_.moves[i]) {
        const Vec3 position = moved_[p].conjugate() * (world_[j].translation - world_[p].translation);
        for (int k = 0; k < 3; ++k) *out++ = position[k];
      }
      if (under_rig_parent_[i] && local[j].rotation.coeffs() == skel_.rest_local[j].rotation.coeffs()) {
        for (int k = 0; k < 3; ++k) *out++ = 0.0;
        continue;
      }
      const Quat channel = i == 0 ? moved_[j] : Quat(moved_[p].conjugate() * moved_[j]);
      const Vec3 zxy = ZxyEulerDegOfUnitQuat(channel.normalized());
      for (int k = 0; k < 3; ++k) *out++ = zxy[k];
    }
  }

 private:
  const Skeleton& skel_;
  BvhLayout layout_;
  std::vector<bool> under_rig_parent_;  // per BVH joint: its BVH parent is its rig parent
  std::vector<Transform> rest_world_, world_;
  std::vector<Quat> moved_;
};

Status WriteBvhFile(const std::string& out_path, const RawBvh& header, std::int64_t num_frames,
                    const BvhRowFunction& row, const OutputOptions& options) {
  AtomicFile file;
  if (Status s = file.Open(out_path); !s) return s;
  file.set_sync(options.sync);
  BvhWriteOptions write_options;
  write_options.decimals = options.bvh_decimals;
  if (Status s = WriteBvhRows(header, num_frames, row, write_options, file.stream()); !s) {
    return Status::Error(fmt::format("{}: {}", out_path, s.message()));
  }
  return file.Commit();
}

}  // namespace

Status TargetMotionToBvh(const Rig& rig, const TargetMotion& motion, RawBvh* out) {
  if (Status s = CheckMotion(rig, motion, rig.path); !s) return s;
  RawBvh bvh;
  const BvhLayout layout = MakeBvhLayout(rig, MovingNodes(rig, motion));
  if (Status s = RigBvhHeader(rig, layout, motion.frame_time_s, motion.num_frames, &bvh); !s) return s;
  bvh.values.resize(static_cast<size_t>(bvh.num_columns) * static_cast<size_t>(motion.num_frames));
  BvhRowMaker rows(rig.skeleton, layout);
  for (std::int64_t f = 0; f < motion.num_frames; ++f) {
    rows.Row(motion.Frame(f), bvh.Row(f));
  }
  *out = std::move(bvh);
  return Status::Ok();
}

Status WriteTargetMotion(const std::string& out_path, const Rig& rig, const TargetMotion& motion,
                         const std::string& animation_name, const OutputOptions& options) {
  if (Status s = CheckMotion(rig, motion, out_path); !s) return s;
  const std::string ext = LowerExtension(out_path);
  if (ext == ".bvh") {
    RawBvh header;
    const BvhLayout layout = MakeBvhLayout(rig, MovingNodes(rig, motion));
    if (Status s = RigBvhHeader(rig, layout, motion.frame_time_s, motion.num_frames, &header); !s) return s;
    BvhRowMaker rows(rig.skeleton, layout);
    return WriteBvhFile(out_path, header, motion.num_frames,
                        [&](std::int64_t f, double* values) { rows.Row(motion.Frame(f), values); }, options);
  }
  if (ext == ".gltf" || ext == ".glb") {
    return WriteGltf(out_path, rig, motion.num_frames, motion.frame_time_s,
                     [&](std::int64_t f, std::vector<Transform>* local) {
                       local->assign(motion.Frame(f), motion.Frame(f) + motion.num_nodes);
                     }, animation_name, options.sync, options.reuse_rig_json, /*frames_held=*/true);
  }
  if (ext == ".dsq") {
    DsqOptions dsq;
    dsq.sequence_name = animation_name;
    dsq.cyclic = options.dsq_cyclic;
    dsq.blend = options.dsq_blend;
    std::vector<DsqNode> nodes;
    if (Status s = DsqNodesForRig(rig, &nodes); !s) return Status::Error(fmt::format("{}: {}", out_path, s.message()));
    return WriteDsqFile(out_path, nodes, motion, dsq);
  }
  if (IsAssimpOutputPath(out_path)) return WriteAssimpMotion(out_path, rig, motion, animation_name);
  return Status::Error(fmt::format("{}: unknown output format '{}'; expected .bvh, .gltf, .glb, .dsq, or onto an Assimp "
                                   "rig .dae or .fbx", out_path, ext));
}

Status WriteAppliedMotion(const std::string& out_path, const RawBvh& source, const Rig& rig, const Cfg& cfg,
                          const ApplyOptions& apply, const std::string& animation_name, const OutputOptions& options) {
  const std::string ext = LowerExtension(out_path);
  if (ext == ".gltf" || ext == ".glb") {
    if (Status s = ValidateCfg(cfg, source, rig, "cfg"); !s) return s;
    if (Status s = CheckFrames(source.num_frames, source.frame_time_s, out_path); !s) return s;
    const ApplyPlan plan = MakeApplyPlan(source, rig, cfg, apply);
    ApplyScratch scratch;
    return WriteGltf(out_path, rig, source.num_frames, source.frame_time_s,
                     [&](std::int64_t f, std::vector<Transform>* local) {
                       local->resize(plan.target_rest_local.size());
                       ApplyPlannedFrame(plan, source, f, &scratch, local->data());
                     },
                     animation_name, options.sync, options.reuse_rig_json, /*frames_held=*/false);
  }
  if (ext != ".bvh") {
    TargetMotion motion;
    if (Status s = ApplyCfg(source, rig, cfg, apply, &motion); !s) return s;
    return WriteTargetMotion(out_path, rig, motion, animation_name, options);
  }
  if (Status s = ValidateCfg(cfg, source, rig, "cfg"); !s) return s;
  if (Status s = CheckFrames(source.num_frames, source.frame_time_s, out_path); !s) return s;
  // Which nodes move is a property of the rig and the cfg (the root line's node, detached
  // nodes), so a few frames spread over the clip find them without a pass over it.
  const Skeleton& skel = rig.skeleton;
  std::vector<bool> moving(skel.size(), false);
  const int carrier = RootTranslationNode(source, cfg, apply);
  if (carrier >= 0) moving[carrier] = true;
  const ApplyPlan plan = MakeApplyPlan(source, rig, cfg, apply);
  ApplyScratch scratch;
  std::vector<Transform> local(plan.target_rest_local.size());
  constexpr int kSamples = 8;
  for (int k = 0; k < kSamples; ++k) {
    ApplyPlannedFrame(plan, source, (source.num_frames - 1) * k / (kSamples - 1), &scratch, local.data());
    for (int j = 0; j < skel.size(); ++j) {
      moving[j] = moving[j] || TranslationDiffers(local[j].translation, skel.rest_local[j].translation);
    }
  }
  const BvhLayout layout = MakeBvhLayout(rig, moving);
  RawBvh header;
  if (Status s = RigBvhHeader(rig, layout, source.frame_time_s, source.num_frames, &header); !s) return s;
  BvhRowMaker rows(skel, layout);
  return WriteBvhFile(out_path, header, source.num_frames, [&](std::int64_t f, double* values) {
    ApplyPlannedFrame(plan, source, f, &scratch, local.data());
    rows.Row(local.data(), values);
  }, options);
}

}  // namespace bvhfit::app
