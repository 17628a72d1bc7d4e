// Inside libbvhfit_assimp.so (src/module.h): the retargeted motion put into a copy of an
// Assimp rig's scene and run through Assimp's exporter (tools/app/output_assimp.h says what
// the file holds; the executable repairs and writes the bytes).
#include "tools/app/assimp/output_assimp_export.h"

#include <cmath>

#include <memory>
#include <vector>

#include <assimp/Exporter.hpp>
#include <assimp/anim.h>
#include <assimp/scene.h>
#include <fmt/format.h>

#include "src/assimp/rig_assimp_import.h"

namespace bvhfit::app {
namespace {

using Mat4 = Eigen::Matrix4d;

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

// The file's bytes from Assimp's exporter, as it writes them (the executable repairs a binary
// FBX: tools/app/output_assimp.cpp).
Status ExportScene(const std::string& out_path, const char* exporter_name, const aiScene& scene, std::string* bytes) {
  Assimp::Exporter exporter;
  const aiExportDataBlob* blob = exporter.ExportToBlob(&scene, exporter_name, 0);
  if (blob == nullptr) {
    return Status::Error(fmt::format("{}: Assimp's {} exporter failed: {}", out_path, exporter_name,
                                     exporter.GetErrorString()));
  }
  if (blob->next != nullptr) {
    return Status::Error(fmt::format("{}: Assimp's {} exporter made more than one file; expected one", out_path,
                                     exporter_name));
  }
  bytes->assign(static_cast<const char*>(blob->data), blob->size);
  return Status::Ok();
}

}  // namespace

Status ExportAssimpMotion(const std::string& out_path, const char* exporter_name, const Rig& rig,
                          const TargetMotion& motion, const std::string& animation_name, std::string* bytes) {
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
  return ExportScene(out_path, exporter_name, *scene, bytes);
}

}  // namespace bvhfit::app
