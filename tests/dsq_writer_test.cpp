// The DSQ writer against the independent reader in tests/dsq_reader.h.
#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "cfg/dsq.h"
#include "tests/dsq_reader.h"
#include "tests/test_util.h"

namespace bvhfit {
namespace {

using bvhfit::testing::DsqFile;
using bvhfit::testing::DsqIntegerSet;
using bvhfit::testing::ReadDsq;
using bvhfit::testing::TorqueQuatToMatrix;

Quat RandomRotation(std::mt19937* rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  Quat q(n(*rng), n(*rng), n(*rng), n(*rng));
  return q.normalized();
}

TargetMotion RandomMotion(int num_nodes, int num_frames, std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-50.0, 50.0);
  TargetMotion m;
  m.num_nodes = num_nodes;
  m.num_frames = num_frames;
  m.frame_time_s = 1.0 / 30.0;
  for (int f = 0; f < num_frames; ++f) {
    for (int n = 0; n < num_nodes; ++n) {
      Transform t;
      t.rotation = RandomRotation(&rng);
      // Only the root moves; other nodes keep a fixed bone offset.
      t.translation = n == 0 ? Vec3(u(rng), u(rng), u(rng)) : Vec3(0.0, 0.0, 1.0 + n);
      m.local.push_back(t);
    }
  }
  return m;
}

std::vector<std::string> NodeNames(int n) {
  std::vector<std::string> names;
  for (int i = 0; i < n; ++i) names.push_back("Bip01 node" + std::to_string(i));
  return names;
}

// The sequence's nodes in motion order; each shape default is RandomMotion's fixed bone
// offset (the root's is the origin, which its random translation never equals).
std::vector<DsqNode> Nodes(int n) {
  std::vector<DsqNode> nodes;
  const std::vector<std::string> names = NodeNames(n);
  for (int i = 0; i < n; ++i) {
    nodes.push_back(DsqNode{i, names[i], Transform{Quat::Identity(), i == 0 ? Vec3::Zero() : Vec3(0.0, 0.0, 1.0 + i)}});
  }
  return nodes;
}

// Quat16 rounding moves each component by <= 0.5/32767; the decoded (unnormalised)
// quaternion then gives a matrix within a few 1e-5 of the exact one.
constexpr double kQuat16MatrixTol = 1.2e-4;

// Keyframe k of node n holds frame min(k, N - 1): a one-frame motion has two keyframes.
void ExpectDecodesTo(const DsqFile& d, const TargetMotion& m, bool blend) {
  const int nk = d.num_keyframes;
  ASSERT_EQ(nk, std::max<int>(2, static_cast<int>(m.num_frames)));
  int slot = 0;
  for (int n = 0; n < m.num_nodes; ++n) {
    if (!d.rotation_matters.Test(n)) continue;
    for (int k = 0; k < nk; ++k, ++slot) {
      const int f = std::min(k, static_cast<int>(m.num_frames) - 1);
      ASSERT_LT(slot, static_cast<int>(d.rotations.size()));
      Mat3 expected = m.Frame(f)[n].rotation.toRotationMatrix();
      if (blend) expected = m.Frame(0)[n].rotation.toRotationMatrix().transpose() * expected;
      const Mat3 got = TorqueQuatToMatrix(d.rotations[slot]);
      EXPECT_LT((got - expected).cwiseAbs().maxCoeff(), kQuat16MatrixTol) << "node " << n << " keyframe " << k;
    }
  }
  EXPECT_EQ(slot, static_cast<int>(d.rotations.size()));
}

DsqOptions Named(const std::string& sequence_name) {
  DsqOptions options;
  options.sequence_name = sequence_name;
  return options;
}

// EncodeDsq, then the independent reader on its bytes (also given back in *bytes).
::testing::AssertionResult EncodeAndRead(const std::vector<DsqNode>& nodes, const TargetMotion& m,
                                         const DsqOptions& options, DsqFile* d, std::string* bytes) {
  const Status s = EncodeDsq(nodes, m, options, bytes);
  if (!s.ok()) return ::testing::AssertionFailure() << "EncodeDsq: " << s.message();
  if (!ReadDsq(*bytes, d)) {
    return ::testing::AssertionFailure() << "short or overlong file, " << bytes->size() << " bytes";
  }
  return ::testing::AssertionSuccess();
}
::testing::AssertionResult EncodeAndRead(const std::vector<DsqNode>& nodes, const TargetMotion& m,
                                         const DsqOptions& options, DsqFile* d) {
  std::string bytes;
  return EncodeAndRead(nodes, m, options, d, &bytes);
}

TEST(DsqWriter, FieldsOfAOneShotSequence) {
  const TargetMotion m = RandomMotion(4, 37, 1);
  std::string bytes;
  DsqFile d;
  ASSERT_TRUE(EncodeAndRead(Nodes(4), m, Named("walk"), &d, &bytes));
  EXPECT_EQ(d.version, 24);
  EXPECT_EQ(d.node_names, NodeNames(4));
  EXPECT_EQ(d.legacy_objects, 0);
  EXPECT_EQ(d.shape_objects, 0);
  // Every node's rotation, 37 keyframes each; only the root translates.
  EXPECT_EQ(d.rotations.size(), 4u * 37u);
  EXPECT_EQ(d.translations.size(), 37u);
  EXPECT_EQ(d.uniform_scales, 0);
  EXPECT_EQ(d.aligned_scales, 0);
  EXPECT_EQ(d.arbitrary_scales, 0);
  EXPECT_EQ(d.ground_frames, 0);
  EXPECT_EQ(d.object_states, 0);
  EXPECT_EQ(d.num_sequences, 1);
  EXPECT_EQ(d.sequence_name, "walk");
  EXPECT_EQ(d.flags, 0u);
  EXPECT_EQ(d.num_keyframes, 37);
  // One-shot: 36 intervals of 1/30 s = 1.2 s.
  EXPECT_NEAR(d.duration, 1.2f, 1e-6);
  EXPECT_EQ(d.priority, 5);
  EXPECT_EQ(d.first_ground_frame, 0);
  EXPECT_EQ(d.num_ground_frames, 0);
  EXPECT_EQ(d.base_rotation, 0);
  EXPECT_EQ(d.base_translation, 0);
  EXPECT_EQ(d.base_scale, 0);
  EXPECT_EQ(d.base_object_state, 0);
  EXPECT_EQ(d.base_decal_state, 0);
  EXPECT_EQ(d.first_trigger, 0);
  EXPECT_EQ(d.num_triggers, 0);
  EXPECT_EQ(d.tool_begin, 0.0f);
  // Nodes 0..3 -> one word 0b1111; translation only node 0 -> 0b1.
  ASSERT_EQ(d.rotation_matters.words.size(), 1u);
  EXPECT_EQ(d.rotation_matters.words[0], 0xFu);
  ASSERT_EQ(d.translation_matters.words.size(), 1u);
  EXPECT_EQ(d.translation_matters.words[0], 0x1u);
  EXPECT_EQ(d.rotation_matters.legacy, 0);
  for (const DsqIntegerSet* s : {&d.scale_matters, &d.decals, &d.ifls, &d.vis_matters, &d.frame_matters,
                                 &d.mat_frame_matters}) {
    EXPECT_EQ(s->legacy, 0);
    EXPECT_TRUE(s->words.empty());
  }
  EXPECT_EQ(d.num_triggers_at_end, 0);
  // Size by hand: version 4; node count 4 + 4 names of (4 + 11) ("Bip01 nodeK" is 11 bytes);
  // two object counts 8; rotations 4 + 4*37 Quat16 of 8; translations 4 + 37 Point3F of 12;
  // 5 empty arrays 20; sequence count 4; name 4 + 4 ("walk"); 14 scalar fields 56;
  // two one-word sets 2*(8 + 4); six empty sets 6*8; trigger count 4.
  const std::size_t expected_size = 4 + (4 + 4 * (4 + 11)) + 8 + (4 + 4 * 37 * 8) + (4 + 37 * 12) + 20 + 4 +
                                    (4 + 4) + 14 * 4 + 2 * (8 + 4) + 6 * 8 + 4;
  EXPECT_EQ(bytes.size(), expected_size);

  ExpectDecodesTo(d, m, false);
  for (int f = 0; f < 37; ++f) {
    const Vec3& t = m.Frame(f)[0].translation;
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(d.translations[f][k], t[k], 1e-5 * (1 + std::abs(t[k])));
  }
}

TEST(DsqWriter, TwoLengthsAndCyclicDuration) {
  for (int frames : {1, 2, 120}) {
    const TargetMotion m = RandomMotion(3, frames, 100 + frames);
    DsqOptions options = Named("run");
    options.cyclic = true;
    DsqFile d;
    ASSERT_TRUE(EncodeAndRead(Nodes(3), m, options, &d));
    EXPECT_EQ(d.flags, 16u);  // Cyclic = BIT(4)
    // A one-frame motion gets two identical keyframes (Torque reads keyframe 1 too).
    const int keyframes = std::max(2, frames);
    EXPECT_EQ(d.num_keyframes, keyframes);
    EXPECT_EQ(d.rotations.size(), 3u * keyframes);
    // Cyclic: the last keyframe blends back to the first over one more frame: N / 30 s.
    EXPECT_NEAR(d.duration, frames / 30.0, 1e-6);
    ExpectDecodesTo(d, m, false);
  }
}

TEST(DsqWriter, SixtyNodeRig) {
  const TargetMotion m = RandomMotion(60, 9, 7);
  DsqFile d;
  ASSERT_TRUE(EncodeAndRead(Nodes(60), m, Named("idle"), &d));
  ASSERT_EQ(d.node_names.size(), 60u);
  EXPECT_EQ(d.node_names[59], "Bip01 node59");
  // 60 members: word 0 all 32 bits, word 1 the low 28 bits = 0x0FFFFFFF.
  ASSERT_EQ(d.rotation_matters.words.size(), 2u);
  EXPECT_EQ(d.rotation_matters.words[0], 0xFFFFFFFFu);
  EXPECT_EQ(d.rotation_matters.words[1], 0x0FFFFFFFu);
  EXPECT_EQ(d.rotation_matters.Count(), 60);
  EXPECT_EQ(d.rotations.size(), 60u * 9u);
  ExpectDecodesTo(d, m, false);
}

TEST(DsqWriter, BlendStoresFramesRelativeToTheFirst) {
  const TargetMotion m = RandomMotion(5, 6, 3);
  DsqOptions options = Named("look");
  options.blend = true;
  DsqFile d;
  ASSERT_TRUE(EncodeAndRead(Nodes(5), m, options, &d));
  EXPECT_EQ(d.flags, 8u);  // Blend = BIT(3)
  ExpectDecodesTo(d, m, true);
  // Frame 0 of every node is the identity: (0,0,0,32767) up to sign.
  for (int n = 0; n < 5; ++n) EXPECT_EQ(std::abs(d.rotations[n * 6][3]), 32767);
  // Root translation relative to frame 0: R0^T (t_f - t_0).
  const Transform& t0 = m.Frame(0)[0];
  const Vec3 rel = t0.rotation.conjugate() * (m.Frame(4)[0].translation - t0.translation);
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(d.translations[4][k], rel[k], 1e-4);
}

TEST(DsqWriter, NeighbouringKeyframesShareAHemisphere) {
  // A node turning steadily about z by 40 degrees per frame for 20 frames passes 180.
  TargetMotion m;
  m.num_nodes = 1;
  m.num_frames = 20;
  m.frame_time_s = 0.1;
  for (int f = 0; f < 20; ++f) m.local.push_back(Transform{RotZ(DegToRad(40.0 * f)), Vec3::Zero()});
  DsqFile d;
  ASSERT_TRUE(EncodeAndRead({DsqNode{0, "root", Transform{}}}, m, Named("spin"), &d));
  for (int f = 1; f < 20; ++f) {
    double dot = 0;
    for (int k = 0; k < 4; ++k) dot += double(d.rotations[f][k]) * d.rotations[f - 1][k];
    EXPECT_GT(dot, 0.0) << "frame " << f;
  }
  ExpectDecodesTo(d, m, false);
}

TEST(DsqWriter, RejectsWhatTorqueCannotRead) {
  const TargetMotion m = RandomMotion(2, 3, 9);
  std::string bytes;
  DsqOptions options;
  options.sequence_name = "";
  EXPECT_FALSE(EncodeDsq(Nodes(2), m, options, &bytes).ok());
  options.sequence_name = std::string(255, 'a');
  EXPECT_FALSE(EncodeDsq(Nodes(2), m, options, &bytes).ok());
  options.sequence_name = "ok";
  EXPECT_FALSE(EncodeDsq(Nodes(3), m, options, &bytes).ok());  // node 2 is not in the motion
  std::vector<DsqNode> unnamed = Nodes(2);
  unnamed[1].name = "";
  EXPECT_FALSE(EncodeDsq(unnamed, m, options, &bytes).ok());
  std::vector<DsqNode> twice = Nodes(2);
  twice[1].motion_node = 0;
  EXPECT_FALSE(EncodeDsq(twice, m, options, &bytes).ok());
  EXPECT_FALSE(EncodeDsq({}, m, options, &bytes).ok());
  TargetMotion empty = m;
  empty.num_frames = 0;
  empty.local.clear();
  EXPECT_FALSE(EncodeDsq(Nodes(2), empty, options, &bytes).ok());
}

TEST(DsqWriter, FileIsWrittenAtomicallyAndNamedAfterItsStem) {
  bvhfit::testing::TempDir dir;
  const TargetMotion m = RandomMotion(2, 4, 11);
  const std::string path = dir.File("walk_fast.dsq");
  ASSERT_TRUE(WriteDsqFile(path, Nodes(2), m, DsqOptions{}).ok());
  DsqFile d;
  ASSERT_TRUE(ReadDsq(bvhfit::testing::ReadFile(path), &d));
  EXPECT_EQ(d.sequence_name, "walk_fast");
  // A failing encode leaves no file behind.
  const std::string bad = dir.File("bad.dsq");
  EXPECT_FALSE(WriteDsqFile(bad, Nodes(3), m, DsqOptions{}).ok());
  EXPECT_FALSE(bvhfit::testing::FileExists(bad));
}

TEST(DsqWriter, OneFrameSourceGivesTwoIdenticalKeyframes) {
  const TargetMotion m = RandomMotion(3, 1, 21);
  for (bool cyclic : {false, true}) {
    DsqOptions options = Named("pose");
    options.cyclic = cyclic;
    DsqFile d;
    ASSERT_TRUE(EncodeAndRead(Nodes(3), m, options, &d));
    ASSERT_EQ(d.num_keyframes, 2);
    ASSERT_EQ(d.rotations.size(), 3u * 2u);
    ASSERT_EQ(d.translations.size(), 2u);  // the root's
    for (int n = 0; n < 3; ++n) EXPECT_EQ(d.rotations[n * 2], d.rotations[n * 2 + 1]) << "node " << n;
    EXPECT_EQ(d.translations[0], d.translations[1]);
    // One frame time, as before: the pose holds for one frame.
    EXPECT_NEAR(d.duration, 1.0 / 30.0, 1e-7);
    ExpectDecodesTo(d, m, false);
  }
}

TEST(DsqWriter, TranslationTracksWhereTheMotionLeavesTheShapeDefault) {
  // Node 1 keeps a translation that is not its shape default in every frame (a bind-pose
  // rest that differs from the node TRS); node 2 keeps its default; node 3 is the cfg's
  // root-translation carrier but stands still; node 0 moves.
  TargetMotion m = RandomMotion(4, 5, 31);
  m.translation_node = 3;
  std::vector<DsqNode> nodes = Nodes(4);
  nodes[1].shape_default.translation = Vec3(0.0, 0.6, 2.0);  // the motion holds (0, 0, 2)
  DsqFile d;
  ASSERT_TRUE(EncodeAndRead(nodes, m, Named("stand"), &d));
  EXPECT_TRUE(d.translation_matters.Test(0));
  EXPECT_TRUE(d.translation_matters.Test(1));
  EXPECT_FALSE(d.translation_matters.Test(2));
  EXPECT_TRUE(d.translation_matters.Test(3));
  ASSERT_EQ(d.translations.size(), 3u * 5u);
  // Node-major: node 1's track follows node 0's five keyframes.
  for (int f = 0; f < 5; ++f) {
    for (int k = 0; k < 3; ++k) {
      EXPECT_NEAR(d.translations[5 + f][k], m.Frame(f)[1].translation[k], 1e-6);
      EXPECT_NEAR(d.translations[10 + f][k], m.Frame(f)[3].translation[k], 1e-6);
    }
  }
}

TEST(DsqWriter, NodesInTheGivenOrderUnderTheGivenNames) {
  // The shape's order is not the motion's: slot s carries motion node order[s].
  const TargetMotion m = RandomMotion(3, 4, 41);
  const std::vector<DsqNode> nodes = {DsqNode{2, "nodes[2]", Transform{Quat::Identity(), Vec3(0, 0, 3)}},
                                      DsqNode{0, "Hips", Transform{}},
                                      DsqNode{1, "TorsoB", Transform{Quat::Identity(), Vec3(0, 0, 2)}}};
  DsqFile d;
  ASSERT_TRUE(EncodeAndRead(nodes, m, Named("order"), &d));
  EXPECT_EQ(d.node_names, (std::vector<std::string>{"nodes[2]", "Hips", "TorsoB"}));
  for (int s = 0; s < 3; ++s) {
    for (int f = 0; f < 4; ++f) {
      const Mat3 expected = m.Frame(f)[nodes[s].motion_node].rotation.toRotationMatrix();
      EXPECT_LT((TorqueQuatToMatrix(d.rotations[s * 4 + f]) - expected).cwiseAbs().maxCoeff(), kQuat16MatrixTol);
    }
  }
  // Only the root (slot 1) leaves its default.
  EXPECT_EQ(d.translation_matters.Count(), 1);
  EXPECT_TRUE(d.translation_matters.Test(1));
}

TEST(DsqWriter, RigNodesOutsideTorquesShapeAreLeftOutAndTheRestKeepTheShapesOrder) {
  // Scene 0 holds nodes 0 and 1 (unnamed, one root: no "ROOT"); node 2 is a root outside
  // the scene, which the rig keeps but assimp never loads.
  bvhfit::testing::TempDir dir;
  Rig rig;
  rig.format = "gltf";
  rig.path = dir.File("outside.gltf");
  bvhfit::testing::WriteFile(rig.path, R"({"asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0]}],
      "nodes": [{"children": [1], "translation": [0, 1, 0]}, {"name": "Hips"}, {"name": "Pole"}]})");
  rig.skeleton.Add("joint_0", kNoParent, Transform{Quat::Identity(), Vec3(0, 1, 0)});
  rig.skeleton.Add("Hips", 0, Transform{});
  rig.skeleton.Add("Pole", kNoParent, Transform{});
  rig.gltf_node = {0, 1, 2};
  std::vector<DsqNode> nodes;
  ASSERT_TRUE(DsqNodesForRig(rig, &nodes).ok());
  ASSERT_EQ(nodes.size(), 2u);
  EXPECT_EQ(nodes[0].name, "nodes[0]");
  EXPECT_EQ(nodes[0].motion_node, 0);
  EXPECT_EQ(nodes[0].shape_default.translation, Vec3(0, 1, 0));
  EXPECT_EQ(nodes[1].name, "Hips");
  EXPECT_EQ(nodes[1].motion_node, 1);
}

}  // namespace
}  // namespace bvhfit
