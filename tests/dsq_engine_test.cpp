// DSQ files bvhfit writes for real rigs, imported the way Torque imports them
// (tests/dsq_engine.h: Torque's shape of the same target file, its names, name lookup,
// node defaults): every track must land on the bone it animates, and the pose Torque
// shows must be the motion's, on every shared rig.
#include <cmath>
#include <cstdio>
#include <cstring>
#include <functional>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <tiny_gltf.h>

#include "cfg/apply.h"
#include "src/bvh.h"
#include "src/gltf_model.h"
#include "src/rig.h"
#include "src/rig_measure.h"
#include "tests/dsq_engine.h"
#include "tests/dsq_reader.h"
#include "tests/rig_motion.h"
#include "tests/test_util.h"
#include "tools/app/output.h"

namespace bvhfit {
namespace {

using testing::DsqFile;
using testing::EngineNode;
using testing::FileExists;
using testing::ReadDsq;
using testing::ReadFile;
using testing::RigSize;
using testing::SharedDataset;
using testing::TempDir;

const char* const kGltfRigs[] = {
    "gltf/khronos_cesium/CesiumMan_embedded.gltf", "gltf/quaternius_cc0/RobotExpressive_robot.glb",
    "gltf/raylib_cc0/girl.glb",                    "gltf/quaternius_cc0/Wizard.glb",
    "gltf/khronos_cesium/RiggedFigure.glb",        "gltf/khronos_cesium/RiggedSimple_embedded.gltf",
    "gltf/raylib_cc0/greenman.glb",                "gltf/fox_bevy/Fox.glb",
    "gltf/synthetic_skins/SimpleSkin_bevy.gltf",   "gltf/synthetic_skins/simple_skin_assimp.gltf",
};

// Every node turns (a different random rotation per node and frame, so a track on the
// wrong node shows); the pelvis carries the root translation; other translations stay at
// the rig's rest, which for a bind-pose rest is not always the node TRS.
TargetMotion RandomMotion(const Rig& rig, int frames, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> n(0, 1);
  const double size = RigSize(rig.skeleton);
  TargetMotion m;
  m.num_nodes = rig.skeleton.size();
  m.num_frames = frames;
  m.frame_time_s = 1.0 / 30;
  m.translation_node = FindPelvis(rig.skeleton);
  for (int f = 0; f < frames; ++f) {
    for (int j = 0; j < m.num_nodes; ++j) {
      Transform t = rig.skeleton.rest_local[j];
      const Vec3 axis = Vec3(n(rng), n(rng), n(rng)).normalized();
      t.rotation = (t.rotation * Quat(Eigen::AngleAxisd(0.6 * n(rng), axis))).normalized();
      if (j == m.translation_node) t.translation += 0.2 * size * Vec3(n(rng), n(rng), n(rng));
      m.local.push_back(t);
    }
  }
  return m;
}

struct Written {
  Rig rig;
  TargetMotion motion;
  DsqFile dsq;
  std::vector<EngineNode> shape;
};

// Loads the rig (bind rest, as bvhfit does by default), writes a DSQ of a random motion
// through the application's writer and reads it back with Torque's shape of the file.
bool WriteAndRead(const std::string& path, int frames, Written* w) {
  TempDir dir;
  EXPECT_TRUE(LoadRig(path, RigLoadOptions{}, &w->rig).ok()) << path;
  w->motion = RandomMotion(w->rig, frames, 7);
  const std::string out = dir.File("clip.dsq");
  const Status s = app::WriteTargetMotion(out, w->rig, w->motion, "clip");
  EXPECT_TRUE(s.ok()) << s.message();
  if (!s.ok()) return false;
  EXPECT_TRUE(ReadDsq(ReadFile(out), &w->dsq)) << out;
  if (w->rig.format == "gltf") {
    tinygltf::Model model;
    EXPECT_TRUE(LoadGltfModel(path, &model).ok());
    w->shape = testing::EngineShapeOfGltf(model);
  } else {
    w->shape = testing::EngineShapeOfBvh(w->rig.skeleton);
  }
  return true;
}

// World matrices of every node of a glTF file with animation `anim` at key `key` (the
// animation's own channels over the file's node graph).
std::vector<Eigen::Matrix4d> GltfWorldAtKey(const tinygltf::Model& model, int anim, size_t key) {
  auto floats = [&](int accessor) {
    const tinygltf::Accessor& a = model.accessors[accessor];
    const tinygltf::BufferView& v = model.bufferViews[a.bufferView];
    const int components = tinygltf::GetNumComponentsInType(a.type);
    std::vector<float> out(a.count * components);
    const size_t stride = v.byteStride ? v.byteStride : components * sizeof(float);
    for (size_t i = 0; i < a.count; ++i) {
      std::memcpy(&out[i * components], model.buffers[v.buffer].data.data() + v.byteOffset + a.byteOffset + i * stride,
                  components * sizeof(float));
    }
    return out;
  };
  std::vector<tinygltf::Node> nodes = model.nodes;
  for (const tinygltf::AnimationChannel& ch : model.animations[anim].channels) {
    const std::vector<float> v = floats(model.animations[anim].samplers[ch.sampler].output);
    tinygltf::Node& node = nodes[ch.target_node];
    if (ch.target_path == "rotation") node.rotation = {v[key * 4], v[key * 4 + 1], v[key * 4 + 2], v[key * 4 + 3]};
    if (ch.target_path == "translation") node.translation = {v[key * 3], v[key * 3 + 1], v[key * 3 + 2]};
    if (ch.target_path == "scale") node.scale = {v[key * 3], v[key * 3 + 1], v[key * 3 + 2]};
    if (ch.target_path != "weights") node.matrix.clear();
  }
  std::vector<int> parent(nodes.size(), -1);
  for (size_t i = 0; i < nodes.size(); ++i) {
    for (int c : nodes[i].children) parent[c] = static_cast<int>(i);
  }
  std::vector<Eigen::Matrix4d> world(nodes.size());
  std::vector<bool> done(nodes.size(), false);
  std::function<const Eigen::Matrix4d&(int)> get = [&](int i) -> const Eigen::Matrix4d& {
    if (!done[i]) {
      const Eigen::Matrix4d local = GltfNodeLocalMatrix(nodes[i]);
      world[i] = parent[i] < 0 ? local : Eigen::Matrix4d(get(parent[i]) * local);
      done[i] = true;
    }
    return world[i];
  };
  for (size_t i = 0; i < nodes.size(); ++i) get(static_cast<int>(i));
  return world;
}

// World position of joint `name` (the ROOT when empty) in every frame of a BVH file.
std::vector<Vec3> BvhJointTrack(const std::string& path, const std::string& name) {
  RawBvh bvh;
  EXPECT_TRUE(ReadBvhFile(path, BvhReadOptions{}, &bvh).ok()) << path;
  int joint = name.empty() ? 0 : -1;
  for (int j = 0; j < bvh.num_joints(); ++j) {
    if (bvh.joints[j].name == name) joint = j;
  }
  EXPECT_GE(joint, 0) << path << " has no joint " << name;
  std::vector<Vec3> out;
  std::vector<Transform> world;
  for (std::int64_t f = 0; f < bvh.num_frames && joint >= 0; ++f) {
    BvhFrameWorld(bvh, f, &world);
    out.push_back(world[joint].translation);
  }
  return out;
}

// World position of shape node `name` at every keyframe of a DSQ, as Torque poses it.
std::vector<Vec3> DsqNodeTrack(const std::string& path, const std::vector<EngineNode>& shape, const std::string& name) {
  DsqFile d;
  EXPECT_TRUE(ReadDsq(ReadFile(path), &d)) << path;
  const int node = testing::EngineFindNode(shape, name);
  EXPECT_GE(node, 0) << name;
  std::vector<Vec3> out;
  for (int k = 0; k < d.num_keyframes && node >= 0; ++k) {
    out.push_back(testing::EngineWorldAtKeyframe(shape, d, k)[node].translation);
  }
  return out;
}

double WorstDistance(const std::vector<Vec3>& a, const std::vector<Vec3>& b) {
  EXPECT_EQ(a.size(), b.size());
  double worst = 0;
  for (size_t i = 0; i < std::min(a.size(), b.size()); ++i) worst = std::max(worst, (a[i] - b[i]).norm());
  return worst;
}

TEST(DsqEngine, EveryTrackIsOnTheBoneItAnimatesUnderTorquesNames) {
  for (const char* relative : kGltfRigs) {
    const std::string path = SharedDataset(relative);
    if (!FileExists(path)) GTEST_SKIP() << "no shared datasets";
    SCOPED_TRACE(relative);
    Written w;
    ASSERT_TRUE(WriteAndRead(path, 6, &w));
    const DsqFile& d = w.dsq;
    ASSERT_EQ(d.num_keyframes, 6);
    // Every rig node is in the sequence once, every DSQ name is a shape node, and the
    // shape node it finds is the rig node whose motion its track holds.
    ASSERT_EQ(d.node_names.size(), static_cast<size_t>(w.rig.skeleton.size()));
    std::vector<bool> seen(w.rig.skeleton.size(), false);
    int rot_slot = 0;
    int previous_shape_index = -1;
    for (size_t i = 0; i < d.node_names.size(); ++i) {
      const int node = testing::EngineFindNode(w.shape, d.node_names[i]);
      ASSERT_GE(node, 0) << "'" << d.node_names[i] << "' is not a node of Torque's shape";
      // TGE copies keyframes in file order: the file's nodes follow the shape's order.
      EXPECT_GT(node, previous_shape_index) << d.node_names[i];
      previous_shape_index = node;
      int rig_node = -1;
      for (int r = 0; r < w.rig.skeleton.size(); ++r) {
        if (w.rig.gltf_node[r] == w.shape[node].gltf_node) rig_node = r;
      }
      ASSERT_GE(rig_node, 0) << d.node_names[i] << " finds glTF node " << w.shape[node].gltf_node;
      EXPECT_FALSE(seen[rig_node]);
      seen[rig_node] = true;
      ASSERT_TRUE(d.rotation_matters.Test(static_cast<int>(i)));
      double worst = 0;
      for (int k = 0; k < d.num_keyframes; ++k) {
        const Mat3 got = testing::TorqueQuatToMatrix(d.rotations[rot_slot * d.num_keyframes + k]);
        const Mat3 expected = w.motion.Frame(k)[rig_node].rotation.toRotationMatrix();
        worst = std::max(worst, (got - expected).cwiseAbs().maxCoeff());
      }
      EXPECT_LT(worst, 1.2e-4) << d.node_names[i] << " holds another node's rotations";
      ++rot_slot;
    }
  }
}

// The round trip: the world pose Torque shows (tracks where the DSQ has them, the file's
// node TRS elsewhere) against the motion's world pose, every rig node, every keyframe.
void ExpectTorqueShowsTheMotion(const Written& w, const std::string& label) {
  std::vector<int> shape_of_rig(w.rig.skeleton.size(), -1);
  for (size_t i = 0; i < w.shape.size(); ++i) {
    for (int r = 0; r < w.rig.skeleton.size(); ++r) {
      const bool same = w.rig.format == "gltf" ? w.shape[i].gltf_node == w.rig.gltf_node[r] && w.shape[i].gltf_node >= 0
                                               : w.shape[i].bvh_joint == r;
      if (same) shape_of_rig[r] = static_cast<int>(i);
    }
  }
  const double size = RigSize(w.rig.skeleton);
  double worst = 0;
  std::string worst_node;
  for (int k = 0; k < w.dsq.num_keyframes; ++k) {
    std::vector<std::string> unmapped;
    const std::vector<Transform> torque = testing::EngineWorldAtKeyframe(w.shape, w.dsq, k, &unmapped);
    EXPECT_TRUE(unmapped.empty()) << label << ": '" << unmapped.front() << "' is not in Torque's shape";
    const std::vector<Transform> local(w.motion.Frame(std::min<std::int64_t>(k, w.motion.num_frames - 1)),
                                       w.motion.Frame(std::min<std::int64_t>(k, w.motion.num_frames - 1)) +
                                           w.motion.num_nodes);
    std::vector<Transform> world;
    LocalToWorld(w.rig.skeleton, local, &world);
    for (int r = 0; r < w.rig.skeleton.size(); ++r) {
      ASSERT_GE(shape_of_rig[r], 0) << label << ": rig node " << r << " has no shape node";
      const double e = (torque[shape_of_rig[r]].translation - world[r].translation).norm() / size;
      if (e > worst) {
        worst = e;
        worst_node = w.rig.skeleton.names[r];
      }
    }
  }
  EXPECT_LE(worst, 1e-3) << label << ": world error " << worst << " of the rig's size at " << worst_node;
  std::printf("%s: worst world error %.2g of the rig's size (%s)\n", label.c_str(), worst, worst_node.c_str());
}

TEST(DsqEngine, TorqueShowsTheMotionOnEverySharedRig) {
  for (const char* relative : kGltfRigs) {
    const std::string path = SharedDataset(relative);
    if (!FileExists(path)) GTEST_SKIP() << "no shared datasets";
    Written w;
    ASSERT_TRUE(WriteAndRead(path, 5, &w)) << relative;
    ExpectTorqueShowsTheMotion(w, relative);
  }
  const std::string bandai = SharedDataset("bvh/bandai_namco/dataset-1_walk_normal_002.bvh");
  Written w;
  ASSERT_TRUE(WriteAndRead(bandai, 5, &w));
  ExpectTorqueShowsTheMotion(w, "Bandai rig");
}

TEST(DsqEngine, TranslationsLeftOutOnlyWhereTheyEqualTheNodeTrs) {
  // girl.glb's bind pose puts its IK joints 0.55-0.65 units from their node TRS: those
  // need tracks even though the motion never moves them.
  const std::string path = SharedDataset("gltf/raylib_cc0/girl.glb");
  if (!FileExists(path)) GTEST_SKIP() << "no shared datasets";
  Written w;
  ASSERT_TRUE(WriteAndRead(path, 4, &w));
  int tracks = 0, left_out = 0;
  for (size_t i = 0; i < w.dsq.node_names.size(); ++i) {
    const int node = testing::EngineFindNode(w.shape, w.dsq.node_names[i]);
    ASSERT_GE(node, 0);
    int rig_node = -1;
    for (int r = 0; r < w.rig.skeleton.size(); ++r) {
      if (w.rig.gltf_node[r] == w.shape[node].gltf_node) rig_node = r;
    }
    ASSERT_GE(rig_node, 0);
    if (w.dsq.translation_matters.Test(static_cast<int>(i))) {
      ++tracks;
      continue;
    }
    ++left_out;
    // Torque keeps the node TRS: it must be the motion's translation in every frame.
    for (std::int64_t f = 0; f < w.motion.num_frames; ++f) {
      const Vec3 d = w.motion.Frame(f)[rig_node].translation - w.shape[node].default_local.translation;
      EXPECT_LT(d.norm(), 1e-4) << w.dsq.node_names[i] << " frame " << f;
    }
  }
  // The pelvis and the IK joints whose bind pose is not their node TRS.
  EXPECT_GE(tracks, 2);
  EXPECT_GT(left_out, 0);
}

TEST(DsqEngine, OneFrameSourceGivesTwoKeyframesThroughTheCli) {
  const std::string source = SharedDataset("bvh/makehuman_cmu/12_03_cmu_mb.bvh");
  const std::string target = SharedDataset("gltf/quaternius_cc0/RobotExpressive_robot.glb");
  if (!FileExists(source) || !FileExists(target)) GTEST_SKIP() << "no shared datasets";
  TempDir dir;
  const std::string one = dir.File("one.bvh");
  auto r = testing::RunCli({"crop", source, "--frames", "10:10", "-o", one});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::string out = dir.File("pose.dsq");
  r = testing::RunCli({"retarget", one, target, "-o", out});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  DsqFile d;
  ASSERT_TRUE(ReadDsq(ReadFile(out), &d));
  ASSERT_EQ(d.num_keyframes, 2);
  for (int s = 0; s < d.rotation_matters.Count(); ++s) EXPECT_EQ(d.rotations[2 * s], d.rotations[2 * s + 1]);
  for (int s = 0; s < d.translation_matters.Count(); ++s) {
    EXPECT_EQ(d.translations[2 * s], d.translations[2 * s + 1]);
  }
}

// One cfg applied three ways: the hips must travel the same world path in the .bvh, the
// .glb and the .dsq (as Torque poses it), on rigs whose hips sit under a dummy root.
TEST(DsqEngine, RootMotionIsTheSameInBvhGlbAndDsqOfOneCfg) {
  const std::string walk = SharedDataset("bvh/assimp_cmu/01_01.bvh");
  const std::string robot = SharedDataset("gltf/quaternius_cc0/RobotExpressive_robot.glb");
  const std::string bandai = SharedDataset("bvh/bandai_namco/dataset-1_walk_normal_002.bvh");
  if (!FileExists(walk) || !FileExists(robot) || !FileExists(bandai)) GTEST_SKIP() << "no shared datasets";
  TempDir dir;
  const std::string source = dir.File("walk.bvh");
  auto r = testing::RunCli({"crop", walk, "--frames", "100:339", "-o", source});
  ASSERT_EQ(r.exit_code, 0) << r.err;

  for (const std::string& target : {robot, bandai}) {
    SCOPED_TRACE(target);
    const bool gltf = target == robot;
    const std::string base = dir.File(gltf ? "robot" : "bandai");
    r = testing::RunCli({"retarget", source, target, "-o", base + ".bvh"});
    ASSERT_EQ(r.exit_code, 0) << r.err;
    for (const char* ext : {".dsq", ".glb"}) {
      if (!gltf && std::string(ext) == ".glb") continue;  // glTF output rewrites a glTF target
      r = testing::RunCli({"apply", source, target, "--cfg", base + ".cfg", "-o", base + ext});
      ASSERT_EQ(r.exit_code, 0) << r.err;
    }
    Rig rig;
    ASSERT_TRUE(LoadRig(target, RigLoadOptions{}, &rig).ok());
    const int pelvis = FindPelvis(rig.skeleton);
    ASSERT_GE(pelvis, 0);
    const double size = RigSize(rig.skeleton);
    std::vector<EngineNode> shape;
    std::string torque_name;  // the pelvis in Torque's shape
    if (gltf) {
      tinygltf::Model model;
      ASSERT_TRUE(LoadGltfModel(target, &model).ok());
      shape = testing::EngineShapeOfGltf(model);
      for (const EngineNode& n : shape) {
        if (n.gltf_node == rig.gltf_node[pelvis]) torque_name = n.name;
      }
    } else {
      shape = testing::EngineShapeOfBvh(rig.skeleton);
      for (const EngineNode& n : shape) {
        if (n.bvh_joint == pelvis) torque_name = n.name;
      }
    }
    ASSERT_FALSE(torque_name.empty());
    // The shape's root (RobotArmature, joint_Root) stands still: no translation track on
    // it, so Torque keeps the root translation its loader gave the shape (computeBounds'
    // adjustCenter/adjustFloor move root-level nodes, and a track would undo that).
    {
      DsqFile d;
      ASSERT_TRUE(ReadDsq(ReadFile(base + ".dsq"), &d));
      for (size_t i = 0; i < d.node_names.size(); ++i) {
        if (testing::EngineFindNode(shape, d.node_names[i]) == 0) {
          EXPECT_FALSE(d.translation_matters.Test(static_cast<int>(i))) << d.node_names[i];
        }
      }
    }
    // The .bvh's root is the hips for glTF rigs (containers folded in); a BVH rig keeps its joints.
    const std::vector<Vec3> from_bvh =
        BvhJointTrack(base + ".bvh", gltf ? std::string() : rig.skeleton.names[pelvis]);
    const std::vector<Vec3> from_dsq = DsqNodeTrack(base + ".dsq", shape, torque_name);
    ASSERT_EQ(from_bvh.size(), 240u);
    EXPECT_LE(WorstDistance(from_bvh, from_dsq) / size, 1e-3) << "hips: .bvh against .dsq";
    // The hips travel: a still root would pass the comparison above trivially.
    double travel = 0;
    for (const Vec3& p : from_dsq) travel = std::max(travel, (p - from_dsq.front()).norm());
    EXPECT_GT(travel / size, 0.1);
    if (gltf) {
      tinygltf::Model out;
      ASSERT_TRUE(LoadGltfModel(base + ".glb", &out).ok());
      std::vector<Vec3> from_glb;
      for (size_t k = 0; k < from_dsq.size(); ++k) {
        from_glb.push_back(GltfWorldAtKey(out, static_cast<int>(out.animations.size()) - 1, k)
                               [rig.gltf_node[pelvis]].block<3, 1>(0, 3));
      }
      EXPECT_LE(WorstDistance(from_glb, from_dsq) / size, 1e-3) << "hips: .glb against .dsq";
    }
  }
}

}  // namespace
}  // namespace bvhfit
