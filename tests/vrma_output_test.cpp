// `bvhfit convert SOURCE -o OUT.vrma` (tools/app/output_vrma.h): the file reads back through
// the project's glTF loader as a VRM Animation (VRMC_vrm_animation 1.0): every humanBones
// node exists, the required bones are there and the eyes are not, node rests have identity
// rotation and no scale, the rest is the VRM T-pose (arms along +-X, legs along -Y, spine
// along +Y, the hips above the floor), rotations are unit quaternions, only the hips are
// translated; and forward kinematics of the file's keys gives the source's world segment
// directions, for a T-pose source (CMU) and sources whose rest is not one (Daz, Bandai).
#include <cmath>
#include <cstring>
#include <map>
#include <set>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <tiny_gltf.h>

#include "src/bvh.h"
#include "src/bvh_axes.h"
#include "src/gltf_model.h"
#include "src/quat_io.h"
#include "tests/gltf_accessors.h"
#include "tests/test_util.h"
#include "tools/app/output_vrma.h"

namespace bvhfit {
namespace {

using testing::ReadFloats;
using testing::RunCli;
using testing::SharedDataset;
using testing::TempDir;

// The file's humanBones: VRM bone name -> node index.
std::map<std::string, int> HumanBones(const tinygltf::Model& model) {
  std::map<std::string, int> out;
  const auto it = model.extensions.find("VRMC_vrm_animation");
  if (it == model.extensions.end()) return out;
  const tinygltf::Value& bones = it->second.Get("humanoid").Get("humanBones");
  for (const std::string& key : bones.Keys()) out[key] = bones.Get(key).Get("node").GetNumberAsInt();
  return out;
}

struct Vrma {
  tinygltf::Model model;
  std::map<std::string, int> bones;
  std::vector<int> parent;                 // per node
  std::vector<std::vector<float>> rotation;  // per node: xyzw per key (empty: not animated)
  std::vector<float> hips_translation;     // xyz per key
  size_t keys = 0;
};

// Converts `source` and reads the result back; fails the test when either step fails.
void ConvertAndRead(const std::string& source, const TempDir& dir, Vrma* out,
                    const std::vector<std::string>& extra = {}) {
  const std::string path = dir.File("out.vrma");
  std::vector<std::string> args = {"convert", source, "-o", path};
  args.insert(args.end(), extra.begin(), extra.end());
  const testing::CliResult r = RunCli(args);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  ASSERT_TRUE(LoadGltfModel(path, &out->model).ok());
  out->bones = HumanBones(out->model);
  const tinygltf::Model& m = out->model;
  out->parent.assign(m.nodes.size(), -1);
  for (size_t i = 0; i < m.nodes.size(); ++i) {
    for (int c : m.nodes[i].children) out->parent[c] = static_cast<int>(i);
  }
  out->rotation.assign(m.nodes.size(), {});
  ASSERT_EQ(m.animations.size(), 1u);
  for (const tinygltf::AnimationChannel& ch : m.animations[0].channels) {
    const tinygltf::AnimationSampler& s = m.animations[0].samplers[ch.sampler];
    EXPECT_EQ(s.interpolation, "LINEAR");
    out->keys = m.accessors[s.input].count;
    if (ch.target_path == "rotation") out->rotation[ch.target_node] = ReadFloats(m, s.output);
    if (ch.target_path == "translation") {
      EXPECT_EQ(ch.target_node, out->bones["hips"]) << "only the hips may be translated";
      out->hips_translation = ReadFloats(m, s.output);
    }
    EXPECT_NE(ch.target_path, "scale");
  }
}

Vec3 NodeTranslation(const tinygltf::Node& n) {
  return n.translation.empty() ? Vec3::Zero() : Vec3(n.translation[0], n.translation[1], n.translation[2]);
}

// Rest world positions of the nodes (rest rotations are identity, checked separately).
std::vector<Vec3> RestPositions(const Vrma& v) {
  std::vector<Vec3> p(v.model.nodes.size(), Vec3::Zero());
  for (size_t i = 0; i < p.size(); ++i) {  // parents come first in bvhfit's files
    const int parent = v.parent[i];
    EXPECT_LT(parent, static_cast<int>(i));
    p[i] = (parent >= 0 ? p[parent] : Vec3::Zero()) + NodeTranslation(v.model.nodes[i]);
  }
  return p;
}

double AngleDeg(const Vec3& a, const Vec3& b) { return RadToDeg(DirectionAngle(a, b)); }

// The structure every .vrma must have, and a T-pose rest.
void ExpectValidVrma(const Vrma& v) {
  const tinygltf::Model& m = v.model;
  EXPECT_NE(std::find(m.extensionsUsed.begin(), m.extensionsUsed.end(), "VRMC_vrm_animation"), m.extensionsUsed.end());
  EXPECT_EQ(m.extensions.at("VRMC_vrm_animation").Get("specVersion").Get<std::string>(), "1.0");
  EXPECT_FALSE(m.extensions.at("VRMC_vrm_animation").Has("expressions"));
  EXPECT_FALSE(m.extensions.at("VRMC_vrm_animation").Has("lookAt"));
  for (const std::string& required : app::RequiredVrmBones()) EXPECT_EQ(v.bones.count(required), 1u) << required;
  EXPECT_EQ(v.bones.count("leftEye") + v.bones.count("rightEye"), 0u) << "the spec forbids eye bones";
  std::set<int> nodes;
  for (const auto& [label, node] : v.bones) {
    ASSERT_GE(node, 0) << label;
    ASSERT_LT(node, static_cast<int>(m.nodes.size())) << label;
    EXPECT_TRUE(nodes.insert(node).second) << label << " shares node " << node;
    const tinygltf::Node& n = m.nodes[node];
    EXPECT_TRUE(n.rotation.empty() && n.scale.empty() && n.matrix.empty()) << label << ": rest must be identity";
    EXPECT_FALSE(v.rotation[node].empty()) << label << " has no rotation track";
  }
  ASSERT_GT(v.keys, 1u);
  ASSERT_EQ(v.hips_translation.size(), v.keys * 3) << "hips translation missing";
  for (size_t i = 0; i < v.rotation.size(); ++i) {
    for (size_t k = 0; k + 3 < v.rotation[i].size(); k += 4) {
      const double norm = std::sqrt(v.rotation[i][k] * v.rotation[i][k] + v.rotation[i][k + 1] * v.rotation[i][k + 1] +
                                    v.rotation[i][k + 2] * v.rotation[i][k + 2] +
                                    v.rotation[i][k + 3] * v.rotation[i][k + 3]);
      ASSERT_NEAR(norm, 1.0, 1e-5) << "node " << i << " key " << k / 4;
    }
  }
  // The VRM T-pose: hips above the floor, the chains along the axes.
  const std::vector<Vec3> p = RestPositions(v);
  auto at = [&](const std::string& label) { return p[v.bones.at(label)]; };
  EXPECT_GT(at("hips").y(), 0.3);
  EXPECT_LT(at("hips").y(), 2.0);
  const struct {
    const char* from;
    const char* to;
    Vec3 direction;
  } chains[] = {{"leftUpperArm", "leftLowerArm", Vec3::UnitX()},   {"leftLowerArm", "leftHand", Vec3::UnitX()},
                {"rightUpperArm", "rightLowerArm", -Vec3::UnitX()}, {"rightLowerArm", "rightHand", -Vec3::UnitX()},
                {"leftUpperLeg", "leftLowerLeg", -Vec3::UnitY()},   {"leftLowerLeg", "leftFoot", -Vec3::UnitY()},
                {"rightUpperLeg", "rightLowerLeg", -Vec3::UnitY()}, {"rightLowerLeg", "rightFoot", -Vec3::UnitY()},
                {"spine", "head", Vec3::UnitY()},                   {"rightUpperLeg", "leftUpperLeg", Vec3::UnitX()}};
  for (const auto& c : chains) {
    EXPECT_LT(AngleDeg(at(c.to) - at(c.from), c.direction), 1e-3) << c.from << " -> " << c.to;
  }
}

// The segments the VRM T-pose fixes, as (bone, candidates for the next bone of its chain).
std::vector<std::pair<std::string, std::vector<std::string>>> ChainSegments() {
  std::vector<std::pair<std::string, std::vector<std::string>>> out;
  const std::vector<std::string> torso = {"spine", "chest", "upperChest", "neck", "head"};
  for (size_t i = 0; i + 1 < torso.size(); ++i) out.push_back({torso[i], {torso.begin() + i + 1, torso.end()}});
  for (const std::string side : {"left", "right"}) {
    out.push_back({side + "Shoulder", {side + "UpperArm"}});
    out.push_back({side + "UpperArm", {side + "LowerArm"}});
    out.push_back({side + "LowerArm", {side + "Hand"}});
    out.push_back({side + "Hand", {side + "MiddleProximal"}});
    for (const std::string finger : {"Index", "Middle", "Ring", "Little"}) {
      out.push_back({side + finger + "Proximal", {side + finger + "Intermediate"}});
      out.push_back({side + finger + "Intermediate", {side + finger + "Distal"}});
    }
    out.push_back({side + "UpperLeg", {side + "LowerLeg"}});
    out.push_back({side + "LowerLeg", {side + "Foot"}});
  }
  return out;
}

// Forward kinematics of the file's keys against the source's world segments along the
// chains the T-pose fixes (each bone to the next bone of its chain), at a spread of keys;
// returns the largest angle in degrees.
double MaxSegmentErrorDeg(const Vrma& v, const std::string& source_path) {
  RawBvh bvh;
  EXPECT_TRUE(ReadBvhFile(source_path, BvhReadOptions{}, &bvh).ok());
  EXPECT_TRUE(ApplySourceUp("auto", &bvh).ok());
  EXPECT_EQ(static_cast<size_t>(bvh.num_frames), v.keys);
  const Skeleton skeleton = BvhSkeleton(bvh);
  const size_t n = v.model.nodes.size();
  std::vector<std::pair<int, int>> segments;  // node pairs
  for (const auto& [from, tails] : ChainSegments()) {
    if (!v.bones.count(from)) continue;
    for (const std::string& to : tails) {
      if (!v.bones.count(to)) continue;
      segments.push_back({v.bones.at(from), v.bones.at(to)});
      break;
    }
  }
  EXPECT_GE(segments.size(), 12u);
  double worst = 0.0;
  std::vector<Transform> world;
  for (size_t key = 0; key < v.keys; key += std::max<size_t>(1, v.keys / 25)) {
    BvhFrameWorld(bvh, static_cast<std::int64_t>(key), &world);
    std::vector<Transform> node_world(n);  // FK of the file: rest translations, keyed rotations
    for (size_t i = 0; i < n; ++i) {
      const std::vector<float>& r = v.rotation[i];
      Transform local;
      local.translation = NodeTranslation(v.model.nodes[i]);
      if (!r.empty()) local.rotation = QuatFromXyzw(r[key * 4], r[key * 4 + 1], r[key * 4 + 2], r[key * 4 + 3]);
      node_world[i] = v.parent[i] >= 0 ? node_world[v.parent[i]] * local : local;
    }
    for (const auto& [from, to] : segments) {
      const int a = skeleton.Find(v.model.nodes[from].name), b = skeleton.Find(v.model.nodes[to].name);
      EXPECT_GE(a, 0);
      EXPECT_GE(b, 0);
      if (a < 0 || b < 0) continue;
      const Vec3 source = world[b].translation - world[a].translation;
      const Vec3 vrma = node_world[to].translation - node_world[from].translation;
      worst = std::max(worst, AngleDeg(source, vrma));
    }
  }
  return worst;
}

TEST(VrmaOutput, CmuTPoseSourceReadsBackAsVrmAnimation) {
  TempDir dir;
  Vrma v;
  ConvertAndRead(SharedDataset("bvh/assimp_cmu/01_01.bvh"), dir, &v);
  ExpectValidVrma(v);
  EXPECT_LT(MaxSegmentErrorDeg(v, SharedDataset("bvh/assimp_cmu/01_01.bvh")), 0.01);
}

TEST(VrmaOutput, APoseSourcesAreBroughtToTheTPose) {
  for (const char* source : {"bvh/makehuman_cmu/02_02_cmu_daz.bvh", "bvh/bandai_namco/dataset-1_walk_normal_002.bvh",
                             "bvh/makehuman_cmu/03_03_cmu_daz_fingers.bvh"}) {
    SCOPED_TRACE(source);
    TempDir dir;
    Vrma v;
    ConvertAndRead(SharedDataset(source), dir, &v);
    ExpectValidVrma(v);
    EXPECT_LT(MaxSegmentErrorDeg(v, SharedDataset(source)), 0.01);
  }
}

TEST(VrmaOutput, MetresPerUnitScalesTheHumanoid) {
  const std::string source = SharedDataset("bvh/assimp_cmu/01_01.bvh");
  TempDir dir_a, dir_b;
  Vrma a, b;
  ConvertAndRead(source, dir_a, &a, {"--metres-per-unit", "0.01"});
  ConvertAndRead(source, dir_b, &b, {"--metres-per-unit", "0.02"});
  const double ha = RestPositions(a)[a.bones.at("hips")].y(), hb = RestPositions(b)[b.bones.at("hips")].y();
  EXPECT_GT(ha, 0);
  EXPECT_NEAR(hb / ha, 2.0, 1e-6);
  ASSERT_EQ(a.hips_translation.size(), b.hips_translation.size());
  EXPECT_NEAR(b.hips_translation[1] / a.hips_translation[1], 2.0, 1e-5);
}

// The Khronos glTF-Validator (an independent reader) finds no error and no warning.
TEST(VrmaOutput, GltfValidatorAcceptsIt) {
  int code = -1;
  const std::string node = testing::RunShell("command -v node 2>/dev/null", &code);
  if (code != 0 || node.empty()) GTEST_SKIP() << "node is not installed: the glTF-Validator check cannot run";
  std::string modules;
  for (const std::string& dir : {std::string(BVHFIT_BINARY_DIR) + "/node_modules-gltf/node_modules",
                                 std::string(BVHFIT_SOURCE_DIR) + "/build/node_modules-gltf/node_modules"}) {
    if (testing::FileExists(dir + "/gltf-validator/package.json")) modules = dir;
  }
  if (modules.empty()) GTEST_SKIP() << "npm gltf-validator is not installed (tools/setup.sh): the check cannot run";
  TempDir dir;
  const std::string out = dir.File("out.vrma");
  const testing::CliResult r = RunCli({"convert", SharedDataset("bvh/makehuman_cmu/03_03_cmu_daz_fingers.bvh"), "-o", out});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::string report = testing::RunShell(
      "node '" + testing::SourcePath("tools/gltf_validate.js") + "' '" + out + "' --modules '" + modules + "' 2>&1", &code);
  EXPECT_EQ(code, 0) << report;
  EXPECT_NE(report.find("errors=0 warnings=0"), std::string::npos) << report;
}

// `retarget SOURCE AVATAR.vrm -o OUT.vrma`: the bones are the avatar's (bvhfit-gen vrm
// --minimal: no chest, upper chest, shoulders, fingers or toes) that the source has, and
// each is nested under the nearest of them.
TEST(VrmaOutput, RetargetKeepsOnlyTheAvatarsBones) {
  TempDir dir;
  const std::string avatar = dir.File("minimal.vrm");
  int code = -1;
  const std::string log = testing::RunShell(
      "'" + std::string(BVHFIT_BINARY_DIR) + "/bin/bvhfit-gen' vrm --minimal -o '" + avatar + "' 2>&1", &code);
  ASSERT_EQ(code, 0) << log;
  const std::string source = SharedDataset("bvh/assimp_cmu/01_01.bvh");
  const std::string out = dir.File("fitted.vrma");
  const testing::CliResult r = RunCli({"retarget", source, avatar, "-o", out});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_FALSE(testing::FileExists(dir.File("fitted.cfg"))) << "a VRM Animation needs no cfg";
  Vrma v;
  ASSERT_TRUE(LoadGltfModel(out, &v.model).ok());
  std::set<std::string> labels;
  for (const auto& [label, node] : HumanBones(v.model)) labels.insert(label);
  const std::set<std::string> expected = {"hips",         "spine",         "neck",          "head",
                                          "leftUpperArm", "leftLowerArm",  "leftHand",      "rightUpperArm",
                                          "rightLowerArm", "rightHand",    "leftUpperLeg",  "leftLowerLeg",
                                          "leftFoot",     "rightUpperLeg", "rightLowerLeg", "rightFoot"};
  EXPECT_EQ(labels, expected);
  const std::map<std::string, int> bones = HumanBones(v.model);
  const std::vector<int>& spine_children = v.model.nodes[bones.at("spine")].children;
  EXPECT_NE(std::find(spine_children.begin(), spine_children.end(), bones.at("leftUpperArm")), spine_children.end())
      << "the upper arm hangs from the spine when there is no shoulder or chest";
}

TEST(VrmaOutput, RetargetOntoARigWithoutVrmLabelsIsRefused) {
  TempDir dir;
  const std::string out = dir.File("out.vrma");
  const std::string rig = testing::SourcePath("datasets/demo_rig.gltf");
  const testing::CliResult r = RunCli({"retarget", SharedDataset("bvh/assimp_cmu/01_01.bvh"), rig, "-o", out});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find(rig), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("VRM humanBones"), std::string::npos) << r.err;
  EXPECT_FALSE(testing::FileExists(out));
}

TEST(VrmaOutput, NonHumanoidIsRefusedWithoutOutput) {
  TempDir dir;
  const std::string bvh = dir.File("chain.bvh");
  testing::WriteFile(bvh,
                     "HIERARCHY\nROOT a\n{\n OFFSET 0 0 0\n CHANNELS 3 Zrotation Xrotation Yrotation\n JOINT b\n {\n"
                     "  OFFSET 0 1 0\n  CHANNELS 3 Zrotation Xrotation Yrotation\n  End Site\n  {\n   OFFSET 0 1 0\n  }\n"
                     " }\n}\nMOTION\nFrames: 2\nFrame Time: 0.1\n0 0 0 0 0 0\n0 10 0 0 0 0\n");
  const std::string out = dir.File("chain.vrma");
  const testing::CliResult r = RunCli({"convert", bvh, "-o", out});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find(bvh), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("hips"), std::string::npos) << r.err;
  EXPECT_FALSE(testing::FileExists(out));
}

TEST(VrmaOutput, BadMetresPerUnitIsRefused) {
  TempDir dir;
  const std::string out = dir.File("out.vrma");
  const testing::CliResult r =
      RunCli({"convert", SharedDataset("bvh/assimp_cmu/01_01.bvh"), "-o", out, "--metres-per-unit", "-1"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("--metres-per-unit"), std::string::npos) << r.err;
  EXPECT_FALSE(testing::FileExists(out));
}

}  // namespace
}  // namespace bvhfit
