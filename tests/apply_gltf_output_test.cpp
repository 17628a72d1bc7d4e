// glTF output: the target file itself plus one animation. Read back with tinygltf (the
// animation evaluated at its keys through the file's own node graph), with Assimp, and
// checked by the Khronos glTF-Validator (npm gltf-validator, via tools/gltf_validate.js).
#include <sys/wait.h>

#include <cstdio>
#include <cstring>
#include <functional>
#include <random>

#include <gtest/gtest.h>
#include <tiny_gltf.h>

#ifdef BVHFIT_HAVE_ASSIMP
#include <assimp/cimport.h>
#include <assimp/scene.h>
#endif

#include "cfg/apply.h"
#include "src/gltf_model.h"
#include "src/quat_io.h"
#include "src/rig_gltf.h"
#include "tests/gltf_accessors.h"
#include "tests/rig_motion.h"
#include "tests/test_util.h"
#include "tools/app/output.h"

namespace bvhfit {
namespace {

using Mat4 = Eigen::Matrix4d;
using testing::ReadFloats;
using testing::SharedDataset;

// Frame 0 is the rest pose.
TargetMotion RandomMotion(const Rig& rig, int frames, int carrier, unsigned seed) {
  return testing::RandomRigMotion(rig, frames, carrier, seed, 1.0 / 30, 1);
}

// World matrices of every node of the file with animation `anim` at key `key`.
std::vector<Mat4> EvaluateAtKey(const tinygltf::Model& model, int anim, size_t key) {
  std::vector<tinygltf::Node> nodes = model.nodes;
  for (const tinygltf::AnimationChannel& ch : model.animations[anim].channels) {
    const tinygltf::AnimationSampler& s = model.animations[anim].samplers[ch.sampler];
    const std::vector<float> v = ReadFloats(model, s.output);
    tinygltf::Node& node = nodes[ch.target_node];
    EXPECT_TRUE(node.matrix.empty()) << "animated node " << ch.target_node << " has a matrix";
    if (ch.target_path == "rotation") node.rotation = {v[key * 4], v[key * 4 + 1], v[key * 4 + 2], v[key * 4 + 3]};
    if (ch.target_path == "translation") node.translation = {v[key * 3], v[key * 3 + 1], v[key * 3 + 2]};
    if (ch.target_path == "scale") node.scale = {v[key * 3], v[key * 3 + 1], v[key * 3 + 2]};
  }
  std::vector<int> parent(nodes.size(), -1);
  for (size_t i = 0; i < nodes.size(); ++i) {
    for (int c : nodes[i].children) parent[c] = static_cast<int>(i);
  }
  std::vector<Mat4> world(nodes.size());
  std::vector<bool> done(nodes.size(), false);
  std::function<const Mat4&(int)> get = [&](int i) -> const Mat4& {
    if (!done[i]) {
      const Mat4 local = GltfNodeLocalMatrix(nodes[i]);
      world[i] = parent[i] < 0 ? local : Mat4(get(parent[i]) * local);
      done[i] = true;
    }
    return world[i];
  };
  for (size_t i = 0; i < nodes.size(); ++i) get(static_cast<int>(i));
  return world;
}

std::vector<Mat4> InverseBindMatrices(const tinygltf::Model& model, int skin) {
  const std::vector<float> v = ReadFloats(model, model.skins[skin].inverseBindMatrices);
  std::vector<Mat4> out(v.size() / 16);
  for (size_t k = 0; k < out.size(); ++k) {
    for (int c = 0; c < 4; ++c) {
      for (int r = 0; r < 4; ++r) out[k](r, c) = v[k * 16 + c * 4 + r];
    }
  }
  return out;
}

std::string Shell(const std::string& command, int* exit_code) { return testing::RunShell(command, exit_code); }

std::string ValidatorModules() {
  for (const std::string& dir : {std::string(BVHFIT_BINARY_DIR) + "/node_modules-gltf/node_modules",
                                 std::string(BVHFIT_SOURCE_DIR) + "/build/node_modules-gltf/node_modules"}) {
    if (testing::FileExists(dir + "/gltf-validator/package.json")) return dir;
  }
  return "";
}

// The validator's error count for each file (-1 when it could not say), in one run.
std::vector<int> ValidatorErrors(const std::vector<std::string>& files, std::string* report) {
  std::string command = "node '" + testing::SourcePath("tools/gltf_validate.js") + "'";
  for (const std::string& f : files) command += " '" + f + "'";
  command += " --modules '" + ValidatorModules() + "' 2>&1";
  int code = -1;
  *report = Shell(command, &code);
  std::vector<int> errors;
  for (const std::string& f : files) {
    const size_t at = report->find(f + ": errors=");
    int n = -1;
    if (at != std::string::npos) std::sscanf(report->c_str() + at + f.size(), ": errors=%d", &n);
    errors.push_back(n);
  }
  return errors;
}


// --- The writer before it streamed, as the oracle for byte identity -----------------
// The glTF writer as it was when it held the whole motion (double TRS per node and
// frame, float vectors appended to buffer 0, tinygltf's own GLB serialiser): the
// streamed writer must give the same file, byte for byte.

void ReferenceDecompose(const Mat4& m, Vec3* t, Quat* r, Vec3* s) {
  *t = m.block<3, 1>(0, 3);
  const Mat3 linear = m.block<3, 3>(0, 0);
  const Mat3 rotation = NearestRotation(linear);
  *r = Quat(rotation).normalized();
  *s = (rotation.transpose() * linear).diagonal();
}

Mat4 ReferenceToMat4(const Transform& t) {
  Mat4 m = Mat4::Identity();
  m.block<3, 3>(0, 0) = t.rotation.toRotationMatrix();
  m.block<3, 1>(0, 3) = t.translation;
  return m;
}

bool ReferenceTranslationDiffers(const Vec3& a, const Vec3& b) { return (a - b).norm() > 1e-7 * (1.0 + b.norm()); }

int ReferenceAddFloats(tinygltf::Model* model, const std::vector<float>& values, int type, size_t count,
                       std::vector<double> min_values = {}, std::vector<double> max_values = {}) {
  if (model->buffers.empty()) model->buffers.emplace_back();
  std::vector<unsigned char>& data = model->buffers[0].data;
  while (data.size() % 4 != 0) data.push_back(0);
  tinygltf::BufferView view;
  view.buffer = 0;
  view.byteOffset = data.size();
  view.byteLength = values.size() * sizeof(float);
  data.resize(data.size() + view.byteLength);
  std::memcpy(data.data() + view.byteOffset, values.data(), view.byteLength);
  model->bufferViews.push_back(view);
  tinygltf::Accessor accessor;
  accessor.bufferView = static_cast<int>(model->bufferViews.size()) - 1;
  accessor.componentType = TINYGLTF_COMPONENT_TYPE_FLOAT;
  accessor.count = count;
  accessor.type = type;
  accessor.minValues = std::move(min_values);
  accessor.maxValues = std::move(max_values);
  model->accessors.push_back(accessor);
  return static_cast<int>(model->accessors.size()) - 1;
}

Status ReferenceWriteGltf(const std::string& out_path, const Rig& rig, const TargetMotion& motion,
                          const std::string& animation_name) {
  tinygltf::Model model;
  if (Status s = LoadGltfModel(rig.path, &model); !s) return s;
  const Skeleton& skel = rig.skeleton;
  const int n = skel.size();
  const std::vector<Transform> rest_world = RestWorld(skel);
  std::vector<Mat4> residual(n);
  for (int j = 0; j < n; ++j) residual[j] = ReferenceToMat4(rest_world[j]).inverse() * rig.gltf_rest_world_matrix[j];
  std::vector<bool> animated(n, false);
  for (int j = 0; j < n; ++j) {
    animated[j] = rig.is_skin_joint[j];
    for (std::int64_t f = 0; f < motion.num_frames && !animated[j]; ++f) {
      const Transform& t = motion.Frame(f)[j];
      animated[j] = AngleBetween(t.rotation, skel.rest_local[j].rotation) > 1e-9 ||
                    ReferenceTranslationDiffers(t.translation, skel.rest_local[j].translation);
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
    for (int j = 0; j < n; ++j) desired[j] = ReferenceToMat4(world[j]) * residual[j];
    for (int j = 0; j < n; ++j) {
      if (!animated[j]) continue;
      const int p = skel.parents[j];
      const Mat4 node_local = p == kNoParent ? desired[j] : Mat4(desired[p].inverse() * desired[j]);
      Vec3 t, s;
      Quat r;
      ReferenceDecompose(node_local, &t, &r, &s);
      if (!rotations[j].empty() && rotations[j].back().dot(r) < 0) r.coeffs() *= -1;
      translations[j].push_back(t);
      rotations[j].push_back(r);
      scales[j].push_back(s);
    }
  }
  std::vector<float> times(frames);
  for (size_t f = 0; f < frames; ++f) times[f] = static_cast<float>(static_cast<double>(f) * motion.frame_time_s);
  const int time_accessor = ReferenceAddFloats(&model, times, TINYGLTF_TYPE_SCALAR, frames, {times.front()}, {times.back()});
  tinygltf::Animation animation;
  animation.name = animation_name;
  auto add_channel = [&](int node, const char* path, const std::vector<float>& values, int type) {
    tinygltf::AnimationSampler sampler;
    sampler.input = time_accessor;
    sampler.output = ReferenceAddFloats(&model, values, type, frames);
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
    if (node.matrix.size() == 16) {
      Vec3 t, s;
      Quat r;
      ReferenceDecompose(GltfNodeLocalMatrix(node), &t, &r, &s);
      node.matrix.clear();
      node.translation = {t.x(), t.y(), t.z()};
      const auto xyzw = QuatToXyzw(r);
      node.rotation.assign(xyzw.begin(), xyzw.end());
      node.scale = {s.x(), s.y(), s.z()};
    }
    std::vector<float> values;
    for (const Quat& q : rotations[j]) {
      for (double v : QuatToXyzw(q.normalized())) values.push_back(static_cast<float>(v));
    }
    add_channel(rig.gltf_node[j], "rotation", values, TINYGLTF_TYPE_VEC4);
    const Vec3 static_t = node.translation.size() == 3 ? Vec3(node.translation[0], node.translation[1], node.translation[2])
                                                       : Vec3::Zero();
    const Vec3 static_s = node.scale.size() == 3 ? Vec3(node.scale[0], node.scale[1], node.scale[2]) : Vec3::Ones();
    bool moves = false, scales_differ = false;
    for (size_t f = 0; f < frames; ++f) {
      moves = moves || ReferenceTranslationDiffers(translations[j][f], static_t);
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
      for (const Vec3& sc : scales[j]) {
        for (int k = 0; k < 3; ++k) values.push_back(static_cast<float>(sc[k]));
      }
      add_channel(rig.gltf_node[j], "scale", values, TINYGLTF_TYPE_VEC3);
    }
  }
  model.animations.push_back(animation);
  return SaveGltfModel(model, out_path);
}

struct Case {
  const char* path;
  RestSource rest;
  const char* carrier;
  const char* out_ext;
};

const Case kCases[] = {
    {"gltf/quaternius_cc0/Wizard.glb", RestSource::kBind, "Root", ".glb"},
    {"gltf/quaternius_cc0/Wizard.glb", RestSource::kNode, "Hips", ".gltf"},
    {"gltf/quaternius_cc0/RobotExpressive_robot.glb", RestSource::kBind, "Hips", ".glb"},
    {"gltf/raylib_cc0/girl.glb", RestSource::kBind, "Root", ".glb"},
    {"gltf/raylib_cc0/greenman.glb", RestSource::kBind, "root", ".glb"},
    {"gltf/khronos_cesium/CesiumMan_embedded.gltf", RestSource::kBind, "joint_2", ".gltf"},
    {"gltf/khronos_cesium/RiggedFigure.glb", RestSource::kBind, "torso_joint_1", ".glb"},
    {"gltf/khronos_cesium/RiggedSimple_embedded.gltf", RestSource::kBind, "Bone", ".glb"},
    {"gltf/fox_bevy/Fox.glb", RestSource::kBind, "b_Root_00", ".glb"},
    {"gltf/synthetic_skins/SimpleSkin_bevy.gltf", RestSource::kBind, "joint_1", ".gltf"},
};

class GltfOutput : public ::testing::Test {
 protected:
  testing::TempDir dir_;
};

TEST_F(GltfOutput, KeepsTheFileAndTheAnimationPlaysTheMotion) {
  int index = 0;
  for (const Case& c : kCases) {
    SCOPED_TRACE(std::string(c.path) + " rest=" + RestSourceName(c.rest));
    Rig rig;
    ASSERT_TRUE(testing::LoadSharedRig(c.path, c.rest, &rig));
    const int carrier = rig.skeleton.Find(c.carrier);
    ASSERT_GE(carrier, 0);
    const TargetMotion motion = RandomMotion(rig, 4, carrier, 100 + index);
    const std::string out = dir_.File("out" + std::to_string(index++) + c.out_ext);
    const Status s = app::WriteTargetMotion(out, rig, motion, "retargeted");
    ASSERT_TRUE(s.ok()) << s.message();

    tinygltf::Model in, got;
    ASSERT_TRUE(LoadGltfModel(SharedDataset(c.path), &in).ok());
    const Status r = LoadGltfModel(out, &got);
    ASSERT_TRUE(r.ok()) << r.message();
    // Everything kept, one animation more.
    EXPECT_EQ(got.nodes.size(), in.nodes.size());
    EXPECT_EQ(got.meshes.size(), in.meshes.size());
    EXPECT_EQ(got.skins.size(), in.skins.size());
    EXPECT_EQ(got.materials.size(), in.materials.size());
    EXPECT_EQ(got.textures.size(), in.textures.size());
    ASSERT_EQ(got.images.size(), in.images.size());
    for (size_t i = 0; i < in.images.size(); ++i) EXPECT_EQ(got.images[i].image, in.images[i].image) << "image " << i;
    ASSERT_EQ(got.animations.size(), in.animations.size() + 1);
    for (size_t i = 0; i < in.animations.size(); ++i) {
      EXPECT_EQ(got.animations[i].name, in.animations[i].name);
      EXPECT_EQ(got.animations[i].channels.size(), in.animations[i].channels.size());
    }
    const int anim = static_cast<int>(got.animations.size()) - 1;
    EXPECT_EQ(got.animations[anim].name, "retargeted");
    for (const tinygltf::AnimationSampler& sampler : got.animations[anim].samplers) {
      EXPECT_EQ(sampler.interpolation, "LINEAR");
      EXPECT_EQ(got.accessors[sampler.input].count, 4u);
    }

    // Key 0 is the rig's rest pose. With the bind pose as rest, every joint's skinning
    // matrix world * IBM must be one and the same matrix: the mesh shows its bind pose.
    const std::vector<Mat4> ibm = InverseBindMatrices(got, rig.skin);
    if (c.rest == RestSource::kBind) {
      const std::vector<Mat4> world = EvaluateAtKey(got, anim, 0);
      const tinygltf::Skin& skin = got.skins[rig.skin];
      const Mat4 first = world[skin.joints[0]] * ibm[0];
      for (size_t k = 1; k < skin.joints.size(); ++k) {
        EXPECT_LT((world[skin.joints[k]] * ibm[k] - first).norm(), 2e-4 * (1 + first.norm())) << "joint " << k;
      }
    }
    // Every key: each skin joint's world position and rotation are the motion's.
    for (size_t key = 0; key < 4; ++key) {
      const std::vector<Mat4> world = EvaluateAtKey(got, anim, key);
      std::vector<Transform> local(motion.Frame(key), motion.Frame(key) + motion.num_nodes), expected;
      LocalToWorld(rig.skeleton, local, &expected);
      double extent = 1e-9;
      for (const Transform& t : expected) extent = std::max(extent, t.translation.norm());
      for (int j = 0; j < rig.skeleton.size(); ++j) {
        if (!rig.is_skin_joint[j]) continue;
        const Mat4& w = world[rig.gltf_node[j]];
        EXPECT_LT((w.block<3, 1>(0, 3) - expected[j].translation).norm(), 1e-4 * extent)
            << "key " << key << " " << rig.skeleton.names[j];
        EXPECT_QUAT_NEAR(Quat(NearestRotation(w.block<3, 3>(0, 0))), expected[j].rotation, 1e-3);
      }
    }
  }
}

TEST_F(GltfOutput, StreamedWriterGivesTheFileTheWholeMotionWriterGave) {
  // Every rig of kCases: bind and node rest, .glb and .gltf, matrix nodes, and rigs whose
  // rest scales give scale channels (Wizard, girl), so both answers of the writer's
  // bounded scale test and its SVD fallback are compared against the whole-motion writer.
  int index = 0;
  for (const Case& c : kCases) {
    SCOPED_TRACE(std::string(c.path) + " rest=" + RestSourceName(c.rest) + " " + c.out_ext);
    Rig rig;
    ASSERT_TRUE(testing::LoadSharedRig(c.path, c.rest, &rig));
    const TargetMotion motion = RandomMotion(rig, 7, rig.skeleton.Find(c.carrier), 300 + index);
    const std::string got = dir_.File("streamed" + std::to_string(index) + c.out_ext);
    const std::string want = dir_.File("reference" + std::to_string(index++) + c.out_ext);
    const Status s = app::WriteTargetMotion(got, rig, motion, "clip");
    ASSERT_TRUE(s.ok()) << s.message();
    ASSERT_TRUE(ReferenceWriteGltf(want, rig, motion, "clip").ok());
    const std::string got_bytes = testing::ReadFile(got), want_bytes = testing::ReadFile(want);
    ASSERT_GT(want_bytes.size(), 1000u);
    EXPECT_TRUE(got_bytes == want_bytes) << "sizes " << got_bytes.size() << " and " << want_bytes.size();
  }
}

TEST_F(GltfOutput, LongClipMadeTwiceGivesTheSameFile) {
  // Past the writer's 64 MiB frame cache, pass 2 makes every frame again instead of
  // keeping pass 1's: the file must not change.
  Rig rig;
  ASSERT_TRUE(LoadRig(SharedDataset("gltf/quaternius_cc0/RobotExpressive_robot.glb"), RigLoadOptions{}, &rig).ok());
  const int frames = static_cast<int>((size_t{64} << 20) / (sizeof(Transform) * rig.skeleton.size())) + 2;
  const TargetMotion motion = RandomMotion(rig, frames, rig.skeleton.Find("Hips"), 77);
  const std::string got = dir_.File("long.glb"), want = dir_.File("long_reference.glb");
  const Status s = app::WriteTargetMotion(got, rig, motion, "long");
  ASSERT_TRUE(s.ok()) << s.message();
  ASSERT_TRUE(ReferenceWriteGltf(want, rig, motion, "long").ok());
  EXPECT_TRUE(testing::ReadFile(got) == testing::ReadFile(want));
}

TEST_F(GltfOutput, InPlaceSaveIsTinygltfsFileByteForByte) {
  // SaveGltfModelInPlace (the BIN chunk from the model's buffer, JSON made without it)
  // against tinygltf's whole-model serialiser, on every rig, to .glb and .gltf, with an
  // odd-sized buffer (BIN padding) and the model left as it was.
  int index = 0;
  for (const Case& c : kCases) {
    for (const char* ext : {".glb", ".gltf"}) {
      SCOPED_TRACE(std::string(c.path) + ext);
      tinygltf::Model model;
      ASSERT_TRUE(LoadGltfModel(SharedDataset(c.path), &model).ok());
      if (index % 2 == 1 && !model.buffers.empty()) model.buffers[0].data.push_back(7);
      const tinygltf::Model before = model;
      const std::string got = dir_.File("inplace" + std::to_string(index) + ext);
      const std::string want = dir_.File("tinygltf" + std::to_string(index++) + ext);
      ASSERT_TRUE(SaveGltfModelInPlace(&model, got).ok());
      ASSERT_TRUE(SaveGltfModel(model, want).ok());
      EXPECT_TRUE(testing::ReadFile(got) == testing::ReadFile(want));
      EXPECT_TRUE(model.buffers == before.buffers) << "the model's buffers changed";
      tinygltf::Model reloaded;
      EXPECT_TRUE(LoadGltfModel(got, &reloaded).ok());
    }
  }
}

TEST_F(GltfOutput, AFileTheProcessHoldsIsCopiedNotParsedAgain) {
  // A command reads its rig for the skeleton (LoadGltfModelShared), the skinned mesh and
  // the output (LoadGltfModel): one parse, the others copies equal to it; a changed file
  // is parsed again.
  const std::string path = dir_.File("rig.glb");
  testing::WriteFile(path, testing::ReadFile(SharedDataset("gltf/khronos_cesium/RiggedFigure.glb")));
  std::shared_ptr<const tinygltf::Model> shared;
  ASSERT_TRUE(LoadGltfModelShared(path, &shared).ok());
  const std::int64_t parses = GltfModelParseCount();
  tinygltf::Model copy;
  ASSERT_TRUE(LoadGltfModel(path, &copy).ok());
  EXPECT_EQ(GltfModelParseCount(), parses);
  EXPECT_TRUE(copy == *shared);
  copy.nodes[0].name = "renamed_for_the_test";
  ASSERT_TRUE(SaveGltfModel(copy, path).ok());
  tinygltf::Model changed;
  ASSERT_TRUE(LoadGltfModel(path, &changed).ok());
  EXPECT_EQ(GltfModelParseCount(), parses + 1);
  EXPECT_EQ(changed.nodes[0].name, "renamed_for_the_test");
  EXPECT_NE(shared->nodes[0].name, "renamed_for_the_test");  // a holder's model never changes under it
}

TEST_F(GltfOutput, KeyTimesThatDoNotIncreaseInFloat32AreRefused) {
  // A hand-made motion bypasses the BVH reader's frame time bounds: 1e-320 s makes every
  // key time 0 in float32, 1e300 s overflows it. Neither may give a file.
  Rig rig;
  ASSERT_TRUE(LoadRig(SharedDataset("gltf/quaternius_cc0/RobotExpressive_robot.glb"), RigLoadOptions{}, &rig).ok());
  for (double frame_time : {1e-320, 1e300}) {
    SCOPED_TRACE(frame_time);
    TargetMotion motion = RandomMotion(rig, 3, rig.skeleton.Find("Hips"), 5);
    motion.frame_time_s = frame_time;
    const std::string out = dir_.File("times.glb");
    const Status s = app::WriteTargetMotion(out, rig, motion, "clip");
    EXPECT_FALSE(s.ok());
    EXPECT_NE(s.message().find(out), std::string::npos) << s.message();
    EXPECT_NE(s.message().find("frame 1"), std::string::npos) << s.message();
    EXPECT_NE(s.message().find("float32"), std::string::npos) << s.message();
    EXPECT_FALSE(testing::FileExists(out));
  }
}

TEST_F(GltfOutput, ValuesBeyondFloat32AreRefusedNamingNodeAndFrame) {
  // Finite doubles a float32 cannot hold (the root 1e41 from the origin) would be
  // written as Infinity; the writers refuse them, naming the node and frame.
  Rig rig;
  ASSERT_TRUE(LoadRig(SharedDataset("gltf/quaternius_cc0/RobotExpressive_robot.glb"), RigLoadOptions{}, &rig).ok());
  const int hips = rig.skeleton.Find("Hips");
  ASSERT_GE(hips, 0);
  TargetMotion motion = RandomMotion(rig, 4, hips, 9);
  motion.local[2 * motion.num_nodes + hips].translation.x() = 1e41;
  for (const char* ext : {".glb", ".gltf", ".dsq"}) {
    SCOPED_TRACE(ext);
    const std::string out = dir_.File(std::string("huge") + ext);
    const Status s = app::WriteTargetMotion(out, rig, motion, "clip");
    EXPECT_FALSE(s.ok());
    EXPECT_NE(s.message().find(out), std::string::npos) << s.message();
    EXPECT_NE(s.message().find("'Hips'"), std::string::npos) << s.message();
    EXPECT_NE(s.message().find("frame 2"), std::string::npos) << s.message();
    EXPECT_FALSE(testing::FileExists(out));
  }
  // Just inside float32: written.
  motion.local[2 * motion.num_nodes + hips].translation.x() = 3e38;
  EXPECT_TRUE(app::WriteTargetMotion(dir_.File("large.glb"), rig, motion, "clip").ok());
}

TEST_F(GltfOutput, ValidatorFindsNoNewErrorsAndAssimpLoadsIt) {
  int code = -1;
  const std::string node = Shell("command -v node", &code);
  if (code != 0 || node.empty()) GTEST_SKIP() << "node is not installed: the glTF-Validator check cannot run";
  ASSERT_FALSE(ValidatorModules().empty()) << "gltf-validator is missing: run tools/setup.sh (npm install --prefix "
                                              "build/node_modules-gltf gltf-validator)";
  std::vector<std::string> files;
  int index = 0;
  for (const Case& c : kCases) {
    Rig rig;
    ASSERT_TRUE(testing::LoadSharedRig(c.path, c.rest, &rig));
    const TargetMotion motion = RandomMotion(rig, 6, rig.skeleton.Find(c.carrier), 7 + index);
    const std::string out = dir_.File("v" + std::to_string(index++) + c.out_ext);
    ASSERT_TRUE(app::WriteTargetMotion(out, rig, motion, "walk").ok());
    files.push_back(SharedDataset(c.path));
    files.push_back(out);
  }
  std::string report;
  const std::vector<int> errors = ValidatorErrors(files, &report);
  for (size_t i = 0; i < files.size(); i += 2) {
    SCOPED_TRACE(files[i]);
    ASSERT_GE(errors[i], 0) << report;
    ASSERT_GE(errors[i + 1], 0) << report;
    // Zero errors; CesiumMan's input already has 210 (non-normalised skin weights, which
    // the output keeps untouched): the output must not add any.
    EXPECT_EQ(errors[i + 1], errors[i]) << report;
    if (files[i].find("CesiumMan") == std::string::npos) {
      EXPECT_EQ(errors[i + 1], 0) << report;
    }

#ifdef BVHFIT_HAVE_ASSIMP
    const aiScene* in_scene = aiImportFile(files[i].c_str(), 0);
    const aiScene* out_scene = aiImportFile(files[i + 1].c_str(), 0);
    ASSERT_NE(out_scene, nullptr) << aiGetErrorString();
    ASSERT_NE(in_scene, nullptr) << aiGetErrorString();
    EXPECT_EQ(out_scene->mNumMeshes, in_scene->mNumMeshes);
    EXPECT_EQ(out_scene->mNumAnimations, in_scene->mNumAnimations + 1);
    bool found = false;
    for (unsigned a = 0; a < out_scene->mNumAnimations; ++a) {
      if (std::string(out_scene->mAnimations[a]->mName.C_Str()) == "walk") {
        found = true;
        EXPECT_GT(out_scene->mAnimations[a]->mNumChannels, 0u);
      }
    }
    EXPECT_TRUE(found);
    aiReleaseImport(in_scene);
    aiReleaseImport(out_scene);
#else
    ADD_FAILURE() << "built without Assimp: the Assimp load-back check did not run";
#endif
  }
}

}  // namespace
}  // namespace bvhfit
