#include "tools/app/output_assimp.h"

#include <cmath>
#include <cstring>

#include <memory>
#include <vector>

#include <assimp/Exporter.hpp>
#include <assimp/anim.h>
#include <assimp/scene.h>
#include <fmt/format.h>

#include "src/gltf_model.h"  // LowerExtension
#include "src/io.h"
#include "src/rig_assimp.h"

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

Mat4 ToMatrix(const Transform& t) {
  Mat4 m = Mat4::Identity();
  m.topLeftCorner<3, 3>() = t.rotation.toRotationMatrix();
  m.topRightCorner<3, 1>() = t.translation;
  return m;
}

aiMatrix4x4 ToAssimp(const Mat4& m) {
  aiMatrix4x4 out;
  for (int r = 0; r < 4; ++r) {
    for (int c = 0; c < 4; ++c) out[r][c] = static_cast<ai_real>(m(r, c));
  }
  return out;
}

bool FitsFloat(const Mat4& m) {
  constexpr double kMax = 3.0e38;
  return m.allFinite() && m.cwiseAbs().maxCoeff() < kMax;
}

// Deletes a scene handed over by the importer (aiScene's destructor frees what it owns).
struct SceneDeleter {
  void operator()(aiScene* scene) const { delete scene; }
};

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

// The scene node of each rig joint, by name (how Assimp's animation channels name nodes);
// nullptr for a joint the scene no longer has, which only a skin joint may not be.
Status FindSceneNodes(const std::string& out_path, const Rig& rig, const aiScene& scene, std::vector<aiNode*>* node) {
  const Skeleton& s = rig.skeleton;
  node->assign(s.size(), nullptr);
  for (int j = 0; j < s.size(); ++j) {
    (*node)[j] = j == 0 && s.parents[j] == kNoParent ? scene.mRootNode : scene.mRootNode->FindNode(s.names[j].c_str());
    if ((*node)[j] == nullptr && rig.is_skin_joint[j]) {
      return Status::Error(fmt::format("{}: {} changed since it was loaded (node '{}' is gone)", out_path, rig.path,
                                       s.names[j]));
    }
  }
  return Status::Ok();
}

// The joints that get a channel: every skin joint, and any other named node (not the
// scene root) whose local transform changes.
std::vector<int> AnimatedJoints(const Rig& rig, const TargetMotion& motion, const std::vector<aiNode*>& node,
                                const aiNode* scene_root) {
  const Skeleton& s = rig.skeleton;
  std::vector<int> channel_joint;
  for (int j = 0; j < s.size(); ++j) {
    bool animated = node[j] != nullptr && j < static_cast<int>(rig.is_skin_joint.size()) && rig.is_skin_joint[j];
    for (std::int64_t f = 0; f < motion.num_frames && !animated && node[j] != nullptr && node[j] != scene_root; ++f) {
      const Transform& t = motion.Frame(f)[j];
      animated = (t.translation - s.rest_local[j].translation).norm() > 1e-7 * (1 + t.translation.norm()) ||
                 t.rotation.angularDistance(s.rest_local[j].rotation) > 1e-7;
    }
    if (animated) channel_joint.push_back(j);
  }
  return channel_joint;
}

// An animation with one channel per animated joint and room for one key per frame.
std::unique_ptr<aiAnimation> MakeAnimation(const std::string& animation_name, const TargetMotion& motion,
                                           const std::vector<aiNode*>& node, const std::vector<int>& channel_joint) {
  auto animation = std::make_unique<aiAnimation>();
  animation->mName = aiString(animation_name);
  // Ticks are seconds: the COLLADA writer takes key times as seconds whatever the rate.
  animation->mTicksPerSecond = 1.0;
  animation->mDuration = static_cast<double>(motion.num_frames - 1) * motion.frame_time_s;
  animation->mNumChannels = static_cast<unsigned>(channel_joint.size());
  animation->mChannels = new aiNodeAnim*[channel_joint.size()];
  const unsigned keys = static_cast<unsigned>(motion.num_frames);
  for (size_t c = 0; c < channel_joint.size(); ++c) {
    aiNodeAnim* channel = new aiNodeAnim();
    animation->mChannels[c] = channel;
    channel->mNodeName = node[channel_joint[c]]->mName;
    channel->mNumPositionKeys = channel->mNumRotationKeys = channel->mNumScalingKeys = keys;
    channel->mPositionKeys = new aiVectorKey[keys];
    channel->mRotationKeys = new aiQuatKey[keys];
    channel->mScalingKeys = new aiVectorKey[keys];
  }
  return animation;
}

// Each channel's keys: the node's local matrix in the file, with the scale the rig's
// rigid rest dropped (rest_world_rigid^-1 * rest_world_matrix) put back on every joint.
Status FillAnimationKeys(const std::string& out_path, const Rig& rig, const TargetMotion& motion,
                         const Mat4& world_from_file, const std::vector<int>& channel_joint, aiAnimation* animation) {
  const Skeleton& s = rig.skeleton;
  const std::vector<Transform> rest = RestWorld(s);
  std::vector<Mat4> keep(s.size());
  for (int j = 0; j < s.size(); ++j) keep[j] = ToMatrix(rest[j].Inverse()) * rig.gltf_rest_world_matrix[j];
  std::vector<Transform> local, world;
  std::vector<Mat4> full(s.size());
  for (std::int64_t f = 0; f < motion.num_frames; ++f) {
    local.assign(motion.Frame(f), motion.Frame(f) + s.size());
    LocalToWorld(s, local, &world);
    for (int j = 0; j < s.size(); ++j) full[j] = ToMatrix(world[j]) * keep[j];
    for (size_t c = 0; c < channel_joint.size(); ++c) {
      const int j = channel_joint[c];
      const int p = s.parents[j];
      const Mat4 parent_world = p == kNoParent ? world_from_file : full[p];
      const Mat4 node_local = parent_world.inverse() * full[j];
      if (!FitsFloat(node_local)) {
        return Status::Error(fmt::format("{}: node '{}' frame {}: its transform does not fit float32", out_path,
                                         s.names[j], f));
      }
      aiVector3D scaling, position;
      aiQuaternion rotation;
      ToAssimp(node_local).Decompose(scaling, rotation, position);
      const double time = static_cast<double>(f) * motion.frame_time_s;
      aiNodeAnim* channel = animation->mChannels[c];
      channel->mPositionKeys[f] = aiVectorKey(time, position);
      channel->mRotationKeys[f] = aiQuatKey(time, rotation);
      channel->mScalingKeys[f] = aiVectorKey(time, scaling);
    }
  }
  return Status::Ok();
}

// Replaces the scene's animations (the loader reads none) with `animation`.
void ReplaceAnimations(std::unique_ptr<aiAnimation> animation, aiScene* scene) {
  for (unsigned a = 0; a < scene->mNumAnimations; ++a) delete scene->mAnimations[a];
  delete[] scene->mAnimations;
  scene->mAnimations = new aiAnimation*[1];
  scene->mAnimations[0] = animation.release();
  scene->mNumAnimations = 1;
}

// The file's bytes from Assimp's exporter; a binary FBX gets the null records and key
// times Assimp's writer gets wrong repaired.
Status ExportScene(const std::string& out_path, const AssimpFormat& format, const aiScene& scene,
                   const TargetMotion& motion, std::string* bytes) {
  Assimp::Exporter exporter;
  const aiExportDataBlob* blob = exporter.ExportToBlob(&scene, format.exporter, 0);
  if (blob == nullptr) {
    return Status::Error(fmt::format("{}: Assimp's {} exporter failed: {}", out_path, format.exporter,
                                     exporter.GetErrorString()));
  }
  if (blob->next != nullptr) {
    return Status::Error(fmt::format("{}: Assimp's {} exporter made more than one file; expected one", out_path,
                                     format.exporter));
  }
  bytes->assign(static_cast<const char*>(blob->data), blob->size);
  if (std::string(format.exporter) == "fbx") {
    std::string repaired;
    if (Status st = RepairFbxNullRecords(*bytes, &repaired); !st) {
      return Status::Error(fmt::format("{}: {} (from Assimp's exporter)", out_path, st.message()));
    }
    *bytes = std::move(repaired);
    FixFbxKeyTimes(bytes, motion.frame_time_s, motion.num_frames);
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
  aiScene* raw = nullptr;
  Mat4 world_from_file;
  if (Status st = ReadAssimpRigScene(rig.path, &raw, &world_from_file); !st) return st;
  std::unique_ptr<aiScene, SceneDeleter> scene(raw);
  std::vector<aiNode*> node;
  if (Status st = FindSceneNodes(out_path, rig, *scene, &node); !st) return st;
  const std::vector<int> channel_joint = AnimatedJoints(rig, motion, node, scene->mRootNode);
  std::unique_ptr<aiAnimation> animation = MakeAnimation(animation_name, motion, node, channel_joint);
  if (Status st = FillAnimationKeys(out_path, rig, motion, world_from_file, channel_joint, animation.get()); !st) {
    return st;
  }
  ReplaceAnimations(std::move(animation), scene.get());
  std::string bytes;
  if (Status st = ExportScene(out_path, *format, *scene, motion, &bytes); !st) return st;
  return WriteFileAtomic(out_path, bytes);
}

}  // namespace bvhfit::app
