#include "tools/app/output.h"

#include <algorithm>
#include <cctype>
#include <cstring>

#include <fmt/format.h>
#include <tiny_gltf.h>

#include "cfg/dsq.h"
#include "src/gltf_model.h"
#include "src/io.h"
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

int AddFloatAccessor(tinygltf::Model* model, const std::vector<float>& values, int type, size_t count,
                     std::vector<double> min_values = {}, std::vector<double> max_values = {}) {
  if (model->buffers.empty()) model->buffers.emplace_back();
  std::vector<unsigned char>& data = model->buffers[0].data;
  while (data.size() % 4 != 0) data.push_back(0);
  tinygltf::BufferView view;
  view.buffer = 0;
  view.byteOffset = data.size();
  view.byteLength = values.size() * sizeof(float);
  const size_t start = data.size();
  data.resize(start + view.byteLength);
  std::memcpy(data.data() + start, values.data(), view.byteLength);
  model->bufferViews.push_back(view);
  tinygltf::Accessor accessor;
  accessor.bufferView = static_cast<int>(model->bufferViews.size()) - 1;
  accessor.byteOffset = 0;
  accessor.componentType = TINYGLTF_COMPONENT_TYPE_FLOAT;
  accessor.count = count;
  accessor.type = type;
  accessor.minValues = std::move(min_values);
  accessor.maxValues = std::move(max_values);
  model->accessors.push_back(accessor);
  return static_cast<int>(model->accessors.size()) - 1;
}

void Decompose(const Mat4& m, Vec3* t, Quat* r, Vec3* s) {
  *t = m.block<3, 1>(0, 3);
  const Mat3 linear = m.block<3, 3>(0, 0);
  const Mat3 rotation = NearestRotation(linear);
  *r = Quat(rotation).normalized();
  *s = (rotation.transpose() * linear).diagonal();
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

Status WriteGltf(const std::string& out_path, const Rig& rig, const TargetMotion& motion,
                 const std::string& animation_name) {
  if (rig.format != "gltf") {
    return Status::Error(fmt::format("{}: glTF output needs a glTF target (it adds the animation to that file); the "
                                     "target {} is {}", out_path, rig.path, rig.format));
  }
  tinygltf::Model model;
  if (Status s = LoadGltfModel(rig.path, &model); !s) return s;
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

  std::vector<bool> animated(n, false);
  for (int j = 0; j < n; ++j) {
    animated[j] = rig.is_skin_joint[j];
    for (std::int64_t f = 0; f < motion.num_frames && !animated[j]; ++f) {
      const Transform& t = motion.Frame(f)[j];
      animated[j] = AngleBetween(t.rotation, skel.rest_local[j].rotation) > 1e-9 ||
                    TranslationDiffers(t.translation, skel.rest_local[j].translation);
    }
  }

  const size_t frames = static_cast<size_t>(motion.num_frames);
  std::vector<std::vector<Vec3>> translations(n), scales(n);
  std::vector<std::vector<Quat>> rotations(n);
  std::vector<Transform> world;
  std::vector<Mat4> desired(n);
  for (std::int64_t f = 0; f < motion.num_frames; ++f) {
    const std::vector<Transform> local(motion.Frame(f), motion.Frame(f) + n);
    LocalToWorld(skel, local, &world);
    for (int j = 0; j < n; ++j) desired[j] = ToMat4(world[j]) * residual[j];
    for (int j = 0; j < n; ++j) {
      if (!animated[j]) continue;
      const int p = skel.parents[j];
      const Mat4 node_local = p == kNoParent ? desired[j] : Mat4(desired[p].inverse() * desired[j]);
      Vec3 t, s;
      Quat r;
      Decompose(node_local, &t, &r, &s);
      if (!rotations[j].empty() && rotations[j].back().dot(r) < 0) r.coeffs() *= -1;  // shortest LINEAR path
      translations[j].push_back(t);
      rotations[j].push_back(r);
      scales[j].push_back(s);
    }
  }

  std::vector<float> times(frames);
  for (size_t f = 0; f < frames; ++f) times[f] = static_cast<float>(static_cast<double>(f) * motion.frame_time_s);
  const int time_accessor = AddFloatAccessor(&model, times, TINYGLTF_TYPE_SCALAR, frames, {times.front()}, {times.back()});

  tinygltf::Animation animation;
  animation.name = animation_name;
  auto add_channel = [&](int node, const char* path, const std::vector<float>& values, int type) {
    tinygltf::AnimationSampler sampler;
    sampler.input = time_accessor;
    sampler.output = AddFloatAccessor(&model, values, type, frames);
    sampler.interpolation = "LINEAR";
    animation.samplers.push_back(sampler);
    tinygltf::AnimationChannel channel;
    channel.sampler = static_cast<int>(animation.samplers.size()) - 1;
    channel.target_node = node;
    channel.target_path = path;
    animation.channels.push_back(channel);
  };
  for (int j = 0; j < n; ++j) {
    if (!animated[j]) continue;
    tinygltf::Node& node = model.nodes[rig.gltf_node[j]];
    MatrixToTrs(&node);
    std::vector<float> values;
    values.reserve(frames * 4);
    for (const Quat& q : rotations[j]) {
      const auto xyzw = QuatToXyzw(q.normalized());
      for (double v : xyzw) values.push_back(static_cast<float>(v));
    }
    add_channel(rig.gltf_node[j], "rotation", values, TINYGLTF_TYPE_VEC4);
    const Vec3 static_t = StaticTranslation(node), static_s = StaticScale(node);
    bool moves = false, scales_differ = false;
    for (size_t f = 0; f < frames; ++f) {
      moves = moves || TranslationDiffers(translations[j][f], static_t);
      scales_differ = scales_differ || (scales[j][f] - static_s).cwiseAbs().maxCoeff() > 1e-6;
    }
    if (moves) {
      values.clear();
      for (const Vec3& t : translations[j]) {
        for (int k = 0; k < 3; ++k) values.push_back(static_cast<float>(t[k]));
      }
      add_channel(rig.gltf_node[j], "translation", values, TINYGLTF_TYPE_VEC3);
    }
    if (scales_differ) {
      values.clear();
      for (const Vec3& s : scales[j]) {
        for (int k = 0; k < 3; ++k) values.push_back(static_cast<float>(s[k]));
      }
      add_channel(rig.gltf_node[j], "scale", values, TINYGLTF_TYPE_VEC3);
    }
  }
  model.animations.push_back(animation);
  return SaveGltfModel(model, out_path);
}

}  // namespace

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
int BvhRootNode(const Rig& rig) { return rig.format == "gltf" ? FindPelvis(rig.skeleton) : 0; }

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
// rest_world_rotation^-1.
class BvhRowMaker {
 public:
  BvhRowMaker(const Skeleton& skeleton, BvhLayout layout)
      : skel_(skeleton), layout_(std::move(layout)), rest_world_(RestWorld(skeleton)), moved_(skeleton.size()) {}
  void Row(const std::vector<Transform>& local, double* row) {
    LocalToWorld(skel_, local, &world_);
    for (int j = 0; j < skel_.size(); ++j) {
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
      const Quat channel = i == 0 ? moved_[j] : Quat(moved_[p].conjugate() * moved_[j]);
      const Vec3 zxy = ZxyEulerDeg(channel.normalized().toRotationMatrix());
      for (int k = 0; k < 3; ++k) *out++ = zxy[k];
    }
  }

 private:
  const Skeleton& skel_;
  BvhLayout layout_;
  std::vector<Transform> rest_world_, world_;
  std::vector<Quat> moved_;
};

Status WriteBvhFile(const std::string& out_path, const RawBvh& header, std::int64_t num_frames,
                    const BvhRowFunction& row, const OutputOptions& options) {
  AtomicFile file;
  if (Status s = file.Open(out_path); !s) return s;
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
  const int n = rig.skeleton.size();
  bvh.values.resize(static_cast<size_t>(bvh.num_columns) * static_cast<size_t>(motion.num_frames));
  BvhRowMaker rows(rig.skeleton, layout);
  for (std::int64_t f = 0; f < motion.num_frames; ++f) {
    rows.Row(std::vector<Transform>(motion.Frame(f), motion.Frame(f) + n), bvh.Row(f));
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
    std::vector<Transform> local;
    return WriteBvhFile(out_path, header, motion.num_frames, [&](std::int64_t f, double* values) {
      local.assign(motion.Frame(f), motion.Frame(f) + motion.num_nodes);
      rows.Row(local, values);
    }, options);
  }
  if (ext == ".gltf" || ext == ".glb") return WriteGltf(out_path, rig, motion, animation_name);
  if (ext == ".dsq") {
    DsqOptions dsq;
    dsq.sequence_name = animation_name;
    dsq.cyclic = options.dsq_cyclic;
    dsq.blend = options.dsq_blend;
    return WriteDsqFile(out_path, rig.skeleton.names, motion, dsq);
  }
  return Status::Error(fmt::format("{}: unknown output format '{}'; expected .bvh, .gltf, .glb or .dsq", out_path, ext));
}

Status WriteAppliedMotion(const std::string& out_path, const RawBvh& source, const Rig& rig, const Cfg& cfg,
                          const ApplyOptions& apply, const std::string& animation_name, const OutputOptions& options) {
  if (LowerExtension(out_path) != ".bvh") {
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
  std::vector<Transform> local;
  constexpr int kSamples = 8;
  for (int k = 0; k < kSamples; ++k) {
    ApplyFrame(source, rig, cfg, apply, (source.num_frames - 1) * k / (kSamples - 1), &local);
    for (int j = 0; j < skel.size(); ++j) {
      moving[j] = moving[j] || TranslationDiffers(local[j].translation, skel.rest_local[j].translation);
    }
  }
  const BvhLayout layout = MakeBvhLayout(rig, moving);
  RawBvh header;
  if (Status s = RigBvhHeader(rig, layout, source.frame_time_s, source.num_frames, &header); !s) return s;
  BvhRowMaker rows(skel, layout);
  return WriteBvhFile(out_path, header, source.num_frames, [&](std::int64_t f, double* values) {
    ApplyFrame(source, rig, cfg, apply, f, &local);
    rows.Row(local, values);
  }, options);
}

}  // namespace bvhfit::app
