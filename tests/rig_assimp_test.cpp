// Target rigs through Assimp (src/rig_assimp.h) and the animation written back with
// Assimp's exporters (tools/app/output_assimp.h).
//
// Test rigs are made here, never copied in: the project's demo rig (datasets/demo_rig.gltf)
// read with Assimp, its content turned to centimetres under an added root node with scale
// 0.01 and a Z-up rotation (as Mixamo and Blender exports have), exported as COLLADA,
// ASCII FBX and binary FBX. The Z-up rotation is Torque's C (TorqueZUpFromYUp), the one
// `--target-up auto` picks for a Z-up rig, so a retarget onto the exported rig must be the
// retarget onto the glTF turned by C.
#include <sys/stat.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <map>

#include <assimp/Exporter.hpp>
#include <assimp/Importer.hpp>
#include <assimp/scene.h>
#include <fmt/format.h>

#include "src/bvh.h"
#include "src/rig.h"
#include "src/rig_assimp.h"
#include "src/rig_measure.h"
#include "tests/test_util.h"
#include "tools/app/output_assimp.h"
#include "tools/render/mesh.h"

namespace bvhfit {
namespace {

using testing::RunCli;

Mat3 ZUp() { return TorqueZUpFromYUp(); }

aiMatrix4x4 RootMatrix(double scale) {
  const Mat3 c = ZUp() * scale;
  aiMatrix4x4 m;
  for (int r = 0; r < 3; ++r) {
    for (int k = 0; k < 3; ++k) m[r][k] = static_cast<ai_real>(c(r, k));
  }
  return m;
}

void ScaleTranslation(aiMatrix4x4* m, ai_real s) {
  m->a4 *= s;
  m->b4 *= s;
  m->c4 *= s;
}

void ScaleSubtree(aiNode* node, ai_real s) {
  ScaleTranslation(&node->mTransformation, s);
  for (unsigned c = 0; c < node->mNumChildren; ++c) ScaleSubtree(node->mChildren[c], s);
}

struct SceneDeleter {
  void operator()(aiScene* s) const { delete s; }
};
using ScenePtr = std::unique_ptr<aiScene, SceneDeleter>;

// The demo rig as a Mixamo/Blender-style scene: content in cm (x100) under "Armature"
// (scale 0.01, Z-up), so the file's top-level units are metres again.
ScenePtr CentimetreZUpDemoRig() {
  Assimp::Importer importer;
  const aiScene* read = importer.ReadFile(testing::SourcePath("datasets/demo_rig.gltf"), 0);
  EXPECT_NE(read, nullptr) << importer.GetErrorString();
  if (read == nullptr) return nullptr;
  ScenePtr scene(importer.GetOrphanedScene());
  aiNode* root = scene->mRootNode;
  for (unsigned c = 0; c < root->mNumChildren; ++c) ScaleSubtree(root->mChildren[c], 100);
  for (unsigned m = 0; m < scene->mNumMeshes; ++m) {
    aiMesh* mesh = scene->mMeshes[m];
    for (unsigned v = 0; v < mesh->mNumVertices; ++v) mesh->mVertices[v] *= 100;
    for (unsigned b = 0; b < mesh->mNumBones; ++b) ScaleTranslation(&mesh->mBones[b]->mOffsetMatrix, 100);
  }
  auto* armature = new aiNode("Armature");
  armature->mTransformation = RootMatrix(0.01);
  armature->mParent = root;
  armature->mNumChildren = root->mNumChildren;
  armature->mChildren = root->mChildren;
  for (unsigned c = 0; c < armature->mNumChildren; ++c) armature->mChildren[c]->mParent = armature;
  root->mChildren = new aiNode*[1]{armature};
  root->mNumChildren = 1;
  return scene;
}

std::string ExportToString(const aiScene& scene, const char* format) {
  Assimp::Exporter exporter;
  const aiExportDataBlob* blob = exporter.ExportToBlob(&scene, format, 0);
  EXPECT_NE(blob, nullptr) << exporter.GetErrorString();
  if (blob == nullptr) return "";
  return std::string(static_cast<const char*>(blob->data), blob->size);
}

// Assimp's FBX writer declares UnitScaleFactor 1 (cm); `cm_per_unit` replaces it.
std::string SetAsciiFbxUnit(std::string text, int cm_per_unit) {
  const std::string key = "\"UnitScaleFactor\", \"double\", \"Number\", \"\", 1";
  const size_t at = text.find(key);
  EXPECT_NE(at, std::string::npos) << "the ASCII FBX has no UnitScaleFactor 1";
  if (at != std::string::npos) text.replace(at, key.size(), key.substr(0, key.size() - 1) + std::to_string(cm_per_unit));
  return text;
}
std::string SetBinaryFbxUnit(std::string bytes, double cm_per_unit) {
  const size_t key = bytes.find("UnitScaleFactor");
  const double one = 1.0;
  std::string pattern = "D";
  pattern.append(reinterpret_cast<const char*>(&one), 8);
  const size_t at = key == std::string::npos ? key : bytes.find(pattern, key);
  EXPECT_TRUE(at != std::string::npos && at - key < 64) << "the binary FBX has no UnitScaleFactor 1.0";
  if (at != std::string::npos) std::memcpy(bytes.data() + at + 1, &cm_per_unit, 8);
  return bytes;
}

struct TestRigs {
  testing::TempDir dir;
  std::string gltf = testing::SourcePath("datasets/demo_rig.gltf");
  std::string dae, fbx_ascii, fbx_binary, fbx_cm;  // fbx_cm: declares 1 unit = 1 cm
};

class AssimpRig : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    rigs_ = new TestRigs();
    ScenePtr scene = CentimetreZUpDemoRig();
    ASSERT_TRUE(scene);
    rigs_->dae = rigs_->dir.File("demo_zup.dae");
    testing::WriteFile(rigs_->dae, ExportToString(*scene, "collada"));
    const std::string ascii = ExportToString(*scene, "fbxa");
    rigs_->fbx_ascii = rigs_->dir.File("demo_zup_ascii.fbx");
    testing::WriteFile(rigs_->fbx_ascii, SetAsciiFbxUnit(ascii, 100));
    rigs_->fbx_cm = rigs_->dir.File("demo_zup_cm.fbx");
    testing::WriteFile(rigs_->fbx_cm, ascii);
    std::string binary;
    ASSERT_TRUE(app::RepairFbxNullRecords(ExportToString(*scene, "fbx"), &binary).ok());
    rigs_->fbx_binary = rigs_->dir.File("demo_zup_binary.fbx");
    testing::WriteFile(rigs_->fbx_binary, SetBinaryFbxUnit(binary, 100.0));
  }
  static void TearDownTestSuite() {
    delete rigs_;
    rigs_ = nullptr;
  }
  static TestRigs* rigs_;
};
TestRigs* AssimpRig::rigs_ = nullptr;

Rig Load(const std::string& path, RestSource rest = RestSource::kBind) {
  Rig rig;
  RigLoadOptions options;
  options.rest = rest;
  const Status s = LoadRig(path, options, &rig);
  EXPECT_TRUE(s.ok()) << s.message();
  return rig;
}

// Every joint of the glTF rig is in `other` with the same parent name, at C * scale *
// its world position, turned by C.
void ExpectSameSkeleton(const Rig& gltf, const Rig& other, double scale, const Mat3& turn = ZUp()) {
  ASSERT_GT(other.skeleton.size(), 0);
  const std::vector<Transform> a = RestWorld(gltf.skeleton), b = RestWorld(other.skeleton);
  const double height = 1.8;
  int compared = 0, skin_joints = 0;
  for (int j = 0; j < gltf.skeleton.size(); ++j) {
    const std::string& name = gltf.skeleton.names[j];
    const int k = other.skeleton.Find(name);
    ASSERT_GE(k, 0) << name << " is missing from " << other.path;
    const int p = gltf.skeleton.parents[j], q = other.skeleton.parents[k];
    if (p != kNoParent) {
      ASSERT_NE(q, kNoParent) << name;
      EXPECT_EQ(other.skeleton.names[q], gltf.skeleton.names[p]) << name;
    }
    EXPECT_LT((b[k].translation - scale * (turn * a[j].translation)).norm(), 1e-4 * height * scale) << name;
    EXPECT_QUAT_NEAR(b[k].rotation, Quat(turn) * a[j].rotation, 1e-4) << name;
    // A bone of the other file is a joint of the glTF's skin (COLLADA's importer drops
    // joints that weight no vertex, so the converse need not hold).
    if (other.is_skin_joint[k]) EXPECT_TRUE(gltf.is_skin_joint[j]) << name;
    skin_joints += other.is_skin_joint[k];
    ++compared;
  }
  EXPECT_EQ(compared, gltf.skeleton.size());
  EXPECT_GE(skin_joints, gltf.skeleton.size() - 2);
}

// Assimp is in libbvhfit_assimp.so (src/module.h): the CLI maps it, and the module, only
// for a command that reads an Assimp rig (tests/modules_test.cpp: the others never do).
TEST_F(AssimpRig, TheCliMapsAssimpThroughItsModuleForAnAssimpRig) {
  ::setenv("BVHFIT_DEBUG_LOADED_LIBRARIES", "1", 1);
  const testing::CliResult r = RunCli({"info", rigs_->dae});
  ::unsetenv("BVHFIT_DEBUG_LOADED_LIBRARIES");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("/libbvhfit_assimp.so\n"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("/libassimp.so"), std::string::npos) << r.err;
  EXPECT_EQ(r.err.find("/libcairo"), std::string::npos) << r.err;
}

TEST_F(AssimpRig, ColladaGivesTheGltfSkeletonTurnedZUp) {
  const Rig gltf = Load(rigs_->gltf);
  const Rig dae = Load(rigs_->dae);
  EXPECT_EQ(dae.format, "assimp");
  ExpectSameSkeleton(gltf, dae, 1.0);
  // The skin's bones plus the nodes above them (Assimp's root, Armature): nothing else.
  int helpers = 0;
  for (bool joint : dae.is_skin_joint) helpers += !joint;
  EXPECT_LE(dae.skeleton.size(), gltf.skeleton.size() + 3);
  EXPECT_GE(helpers, 1);
}

TEST_F(AssimpRig, AsciiAndBinaryFbxGiveTheGltfSkeletonTurnedZUp) {
  const Rig gltf = Load(rigs_->gltf);
  for (const std::string& path : {rigs_->fbx_ascii, rigs_->fbx_binary}) {
    SCOPED_TRACE(path);
    ExpectSameSkeleton(gltf, Load(path), 1.0);
    for (const std::string& name : Load(path).skeleton.names) {
      EXPECT_EQ(name.find("$AssimpFbx$"), std::string::npos) << "pivot helper " << name << " was not folded";
    }
  }
}

TEST_F(AssimpRig, FbxPivotsAndPreRotationsMakeNoHelperNodes) {
  // Maya/Max-style transforms on one bone: a pre-rotation and a rotation pivot, which
  // Assimp would otherwise split into "spine_01_$AssimpFbx$_..." helper nodes.
  std::string text = testing::ReadFile(rigs_->fbx_ascii);
  const size_t model = text.find("\"Model::spine_01\"");
  ASSERT_NE(model, std::string::npos);
  const size_t props = text.find("Properties70:  {\n", model);
  ASSERT_NE(props, std::string::npos);
  text.insert(props + std::strlen("Properties70:  {\n"),
              "\t\t\tP: \"PreRotation\", \"Vector3D\", \"Vector\", \"\", 0, 0, 30\n"
              "\t\t\tP: \"RotationPivot\", \"Vector3D\", \"Vector\", \"\", 0, 0.05, 0\n");
  const std::string path = rigs_->dir.File("pivots.fbx");
  testing::WriteFile(path, text);
  const Rig rig = Load(path);
  for (const std::string& name : rig.skeleton.names) {
    EXPECT_EQ(name.find("$AssimpFbx$"), std::string::npos) << "helper node " << name;
  }
  // The bind pose comes from the skin, which the node transforms do not change.
  ExpectSameSkeleton(Load(rigs_->gltf), rig, 1.0);
}

TEST_F(AssimpRig, FbxUnitScaleFactorIsApplied) {
  // The same file declaring centimetres: the rig is 100 times smaller (metres).
  ExpectSameSkeleton(Load(rigs_->gltf), Load(rigs_->fbx_cm), 0.01);
}

TEST_F(AssimpRig, FbxUpAxisIsApplied) {
  // The same file declaring Z up (3ds Max's axes: up +Z, front -Y, right +X): the loader
  // turns it Y-up, so the rig is the Z-up one turned once more, file Z to Y.
  std::string text = testing::ReadFile(rigs_->fbx_ascii);
  for (const auto& [from, to] : {std::pair{"\"UpAxis\", \"int\", \"Integer\", \"\", 1", "\"UpAxis\", \"int\", \"Integer\", \"\", 2"},
                                 std::pair{"\"FrontAxis\", \"int\", \"Integer\", \"\", 2", "\"FrontAxis\", \"int\", \"Integer\", \"\", 1"},
                                 std::pair{"\"FrontAxisSign\", \"int\", \"Integer\", \"\", 1",
                                           "\"FrontAxisSign\", \"int\", \"Integer\", \"\", -1"}}) {
    const size_t at = text.find(from);
    ASSERT_NE(at, std::string::npos) << from;
    text.replace(at, std::strlen(from), to);
  }
  const std::string path = rigs_->dir.File("declared_zup.fbx");
  testing::WriteFile(path, text);
  Mat3 y_from_z;
  y_from_z << 1, 0, 0, 0, 0, 1, 0, -1, 0;
  ExpectSameSkeleton(Load(rigs_->gltf), Load(path), 1.0, y_from_z * ZUp());
}

TEST_F(AssimpRig, NodeRestAgreesWithBindRestWhenTheFileIsInItsBindPose) {
  ExpectSameSkeleton(Load(rigs_->gltf, RestSource::kNode), Load(rigs_->dae, RestSource::kNode), 1.0);
}

TEST_F(AssimpRig, MeshAndFloorMatchTheGltf) {
  const Rig gltf = Load(rigs_->gltf), dae = Load(rigs_->dae);
  ASSERT_TRUE(dae.mesh);
  render::SkinnedMesh a, b;
  ASSERT_TRUE(render::LoadSkinnedMesh(gltf, &a).ok());
  const Status s = render::LoadSkinnedMesh(dae, &b);
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_EQ(a.triangles.size(), b.triangles.size());
  // COLLADA's importer unshares vertices (one per triangle corner), so the counts differ:
  // compare the bounding boxes of the rest skin.
  Vec3 lo_a = Vec3::Constant(1e9), hi_a = -lo_a, lo_b = lo_a, hi_b = hi_a;
  for (const Vec3& p : a.rest_positions) lo_a = lo_a.cwiseMin(ZUp() * p), hi_a = hi_a.cwiseMax(ZUp() * p);
  for (const Vec3& p : b.rest_positions) lo_b = lo_b.cwiseMin(p), hi_b = hi_b.cwiseMax(p);
  EXPECT_LT((lo_a - lo_b).norm(), 1e-3);
  EXPECT_LT((hi_a - hi_b).norm(), 1e-3);
  std::string floor_what;
  EXPECT_NEAR(RestFloorHeight(dae, Vec3::UnitZ(), &floor_what), RestFloorHeight(gltf, Vec3::UnitY()), 1e-4);
  EXPECT_NE(floor_what.find("vertex"), std::string::npos) << floor_what;
}

// World positions by joint name, per frame, of a BVH file.
std::map<std::string, std::vector<Vec3>> BvhWorldByName(const std::string& path) {
  RawBvh bvh;
  const Status s = ReadBvhFile(path, BvhReadOptions{}, &bvh);
  EXPECT_TRUE(s.ok()) << s.message();
  std::map<std::string, std::vector<Vec3>> out;
  std::vector<Transform> world;
  for (std::int64_t f = 0; f < bvh.num_frames; ++f) {
    BvhFrameWorld(bvh, f, &world);
    for (size_t j = 0; j < bvh.joints.size(); ++j) out[bvh.joints[j].name].push_back(world[j].translation);
  }
  return out;
}

// Segment directions (parent -> joint, joints by name) of `b` equal C times those of `a`.
void ExpectDirectionsTurnedByC(const std::map<std::string, std::vector<Vec3>>& a,
                               const std::map<std::string, std::vector<Vec3>>& b,
                               const std::vector<std::pair<std::string, std::string>>& segments, double max_deg) {
  double worst = 0;
  int compared = 0;
  for (const auto& [from, to] : segments) {
    ASSERT_TRUE(a.count(from) && a.count(to) && b.count(from) && b.count(to)) << from << " -> " << to;
    const auto &a0 = a.at(from), &a1 = a.at(to), &b0 = b.at(from), &b1 = b.at(to);
    ASSERT_EQ(a0.size(), b0.size());
    for (size_t f = 0; f < a0.size(); ++f) {
      const Vec3 da = ZUp() * (a1[f] - a0[f]), db = b1[f] - b0[f];
      if (da.norm() < 1e-6 || db.norm() < 1e-6) continue;
      worst = std::max(worst, RadToDeg(std::acos(std::clamp(da.normalized().dot(db.normalized()), -1.0, 1.0))));
      ++compared;
    }
  }
  EXPECT_GT(compared, 0);
  EXPECT_LT(worst, max_deg);
  std::printf("segment directions: worst %.4f deg over %d segment-frames\n", worst, compared);
}

const std::vector<std::pair<std::string, std::string>>& Segments() {
  static const std::vector<std::pair<std::string, std::string>> segments = {
      {"pelvis", "spine_03"}, {"spine_03", "head"},     {"thigh_l", "calf_l"},      {"calf_l", "foot_l"},
      {"thigh_r", "calf_r"},  {"calf_r", "foot_r"},     {"upperarm_l", "lowerarm_l"}, {"lowerarm_l", "hand_l"},
      {"upperarm_r", "lowerarm_r"}, {"lowerarm_r", "hand_r"}, {"foot_l", "ball_l"}, {"clavicle_r", "upperarm_r"}};
  return segments;
}

TEST_F(AssimpRig, RetargetOntoColladaAndFbxEqualsRetargetOntoTheGltf) {
  const std::string walk = testing::SourcePath("datasets/walk_cmu31.bvh");
  const std::string reference = rigs_->dir.File("onto_gltf.bvh");
  testing::CliResult r = RunCli({"retarget", walk, rigs_->gltf, "-o", reference});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto a = BvhWorldByName(reference);
  for (const std::string& rig : {rigs_->dae, rigs_->fbx_binary}) {
    SCOPED_TRACE(rig);
    const std::string out = rig + ".retargeted.bvh";
    r = RunCli({"retarget", walk, rig, "-o", out});
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const auto b = BvhWorldByName(out);
    ExpectDirectionsTurnedByC(a, b, Segments(), 0.5);
    // The floor and scale too: the hips travel the same path, turned by C.
    const auto &ha = a.at("pelvis"), &hb = b.at("pelvis");
    double worst = 0;
    for (size_t f = 0; f < ha.size(); ++f) worst = std::max(worst, (ZUp() * ha[f] - hb[f]).norm());
    EXPECT_LT(worst, 2e-3) << "pelvis path differs by up to " << worst << " m";
    std::printf("pelvis path: worst %.6f m\n", worst);
  }
}

// World positions by node name at frame `f` of an animated scene read with Assimp: each
// channel's key nearest to the frame's time sets its node, the rest keep their transforms.
std::map<std::string, Vec3> AssimpWorldAtFrame(const aiScene& scene, double frame_time_s, int f) {
  std::map<std::string, aiMatrix4x4> local;
  if (scene.mNumAnimations > 0) {
    const aiAnimation& anim = *scene.mAnimations[0];
    const double tps = anim.mTicksPerSecond > 0 ? anim.mTicksPerSecond : 1.0 / frame_time_s;
    const double t = f * frame_time_s * tps;
    for (unsigned c = 0; c < anim.mNumChannels; ++c) {
      const aiNodeAnim& ch = *anim.mChannels[c];
      auto nearest = [&](auto* keys, unsigned n) {
        unsigned best = 0;
        for (unsigned k = 1; k < n; ++k) {
          if (std::abs(keys[k].mTime - t) < std::abs(keys[best].mTime - t)) best = k;
        }
        return keys[best].mValue;
      };
      const aiVector3D s = ch.mNumScalingKeys ? nearest(ch.mScalingKeys, ch.mNumScalingKeys) : aiVector3D(1, 1, 1);
      const aiQuaternion q = ch.mNumRotationKeys ? nearest(ch.mRotationKeys, ch.mNumRotationKeys) : aiQuaternion();
      const aiVector3D p = ch.mNumPositionKeys ? nearest(ch.mPositionKeys, ch.mNumPositionKeys) : aiVector3D();
      local[ch.mNodeName.C_Str()] = aiMatrix4x4(s, q, p);
    }
  }
  std::map<std::string, Vec3> out;
  std::vector<std::pair<const aiNode*, aiMatrix4x4>> stack = {{scene.mRootNode, aiMatrix4x4()}};
  while (!stack.empty()) {
    auto [node, parent] = stack.back();
    stack.pop_back();
    const auto it = local.find(node->mName.C_Str());
    const aiMatrix4x4 world = parent * (it != local.end() ? it->second : node->mTransformation);
    out[node->mName.C_Str()] = Vec3(world.a4, world.b4, world.c4);
    for (unsigned c = 0; c < node->mNumChildren; ++c) stack.emplace_back(node->mChildren[c], world);
  }
  return out;
}

TEST_F(AssimpRig, DaeAndFbxOutputsPlayTheGlbOfTheSameRetarget) {
  const std::string walk = testing::SourcePath("datasets/walk_cmu31.bvh");
  const std::string glb = rigs_->dir.File("walk_gltf.glb");
  testing::CliResult r = RunCli({"retarget", walk, rigs_->gltf, "-o", glb});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  RawBvh source;
  ASSERT_TRUE(ReadBvhFile(walk, BvhReadOptions{}, &source).ok());
  Assimp::Importer glb_importer;
  const aiScene* reference = glb_importer.ReadFile(glb, 0);
  ASSERT_NE(reference, nullptr) << glb_importer.GetErrorString();
  for (const auto& [rig, out_name] : {std::pair{rigs_->dae, "walk.dae"}, std::pair{rigs_->fbx_binary, "walk.fbx"}}) {
    SCOPED_TRACE(out_name);
    const std::string out = rigs_->dir.File(out_name);
    r = RunCli({"retarget", walk, rig, "-o", out});
    ASSERT_EQ(r.exit_code, 0) << r.err;
    Assimp::Importer importer;
    const aiScene* written = importer.ReadFile(out, 0);
    ASSERT_NE(written, nullptr) << importer.GetErrorString();
    ASSERT_EQ(written->mNumAnimations, 1u);
    EXPECT_GT(written->mAnimations[0]->mNumChannels, 20u);
    EXPECT_EQ(written->mNumMeshes, reference->mNumMeshes);
    double worst = 0;
    int compared = 0;
    for (int f = 0; f < source.num_frames; f += 7) {
      const auto a = AssimpWorldAtFrame(*reference, source.frame_time_s, f);
      const auto b = AssimpWorldAtFrame(*written, source.frame_time_s, f);
      for (const auto& [from, to] : Segments()) {
        for (const std::string& name : {from, to}) {
          ASSERT_TRUE(a.count(name) && b.count(name)) << name;
          worst = std::max(worst, (ZUp() * a.at(name) - b.at(name)).norm());
          ++compared;
        }
      }
    }
    EXPECT_GT(compared, 100);
    EXPECT_LT(worst, 3e-3) << "joint world positions differ from the .glb's by up to " << worst << " m";
    std::printf("%s vs .glb: worst joint %.6f m over %d joint-frames\n", out_name, worst, compared);
  }
}

// DirectX .x: no exporter writes skins, so a two-bone file is written by hand. Bones run
// along +Y (the axis the importer's handedness flip of Z leaves alone).
TEST(AssimpRigX, TwoBoneSkinnedMeshGivesItsBonesAndBindPose) {
  testing::TempDir dir;
  const std::string path = dir.File("two_bones.x");
  testing::WriteFile(path, R"(xof 0303txt 0032
Frame Root {
  FrameTransformMatrix { 1.0,0.0,0.0,0.0, 0.0,1.0,0.0,0.0, 0.0,0.0,1.0,0.0, 0.0,0.0,0.0,1.0;; }
  Frame Upper {
    FrameTransformMatrix { 1.0,0.0,0.0,0.0, 0.0,1.0,0.0,0.0, 0.0,0.0,1.0,0.0, 0.0,0.5,0.0,1.0;; }
    Frame Lower {
      FrameTransformMatrix { 1.0,0.0,0.0,0.0, 0.0,1.0,0.0,0.0, 0.0,0.0,1.0,0.0, 0.0,1.0,0.0,1.0;; }
    }
  }
  Frame Body {
    FrameTransformMatrix { 1.0,0.0,0.0,0.0, 0.0,1.0,0.0,0.0, 0.0,0.0,1.0,0.0, 0.0,0.0,0.0,1.0;; }
    Mesh body {
      4;
      0.0;0.5;0.0;, 0.2;0.5;0.0;, 0.0;1.5;0.0;, 0.2;1.5;0.0;;
      2;
      3;0,1,2;, 3;1,3,2;;
      XSkinMeshHeader { 1; 1; 2; }
      SkinWeights { "Upper"; 2; 0,1; 1.0,1.0;
        1.0,0.0,0.0,0.0, 0.0,1.0,0.0,0.0, 0.0,0.0,1.0,0.0, 0.0,-0.5,0.0,1.0;; }
      SkinWeights { "Lower"; 2; 2,3; 1.0,1.0;
        1.0,0.0,0.0,0.0, 0.0,1.0,0.0,0.0, 0.0,0.0,1.0,0.0, 0.0,-1.5,0.0,1.0;; }
    }
  }
}
)");
  Rig rig;
  const Status s = LoadRig(path, RigLoadOptions{}, &rig);
  ASSERT_TRUE(s.ok()) << s.message();
  const int upper = rig.skeleton.Find("Upper"), lower = rig.skeleton.Find("Lower");
  ASSERT_GE(upper, 0);
  ASSERT_GE(lower, 0);
  EXPECT_EQ(rig.skeleton.parents[lower], upper);
  EXPECT_TRUE(rig.is_skin_joint[upper] && rig.is_skin_joint[lower]);
  EXPECT_LT(rig.skeleton.Find("Body"), 0) << "a mesh node is not part of the skeleton";
  const std::vector<Transform> world = RestWorld(rig.skeleton);
  EXPECT_LT((world[upper].translation - Vec3(0, 0.5, 0)).norm(), 1e-6);
  EXPECT_LT((world[lower].translation - Vec3(0, 1.5, 0)).norm(), 1e-6);
  ASSERT_TRUE(rig.mesh);
  EXPECT_EQ(rig.mesh->triangles.size(), 2u);
  EXPECT_NEAR(RestFloorHeight(rig, Vec3::UnitY()), 0.5, 1e-6);
}

TEST(AssimpRigBadInput, UnreadableFileExitsTwoWithAssimpsMessageAndTheName) {
  testing::TempDir dir;
  const std::string bad = dir.File("broken.fbx");
  testing::WriteFile(bad, "Kaydara FBX Binary  \0\x1a\0 not really an FBX file at all, only its first words");
  const std::string walk = testing::SourcePath("datasets/walk_cmu31.bvh");
  for (const std::vector<std::string>& args :
       {std::vector<std::string>{"info", bad}, {"retarget", walk, bad, "-o", dir.File("out.bvh")},
        {"map", walk, bad}}) {
    const testing::CliResult r = RunCli(args);
    EXPECT_EQ(r.exit_code, 2) << args[0] << ": " << r.err;
    EXPECT_NE(r.err.find(bad), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("Assimp could not read the file"), std::string::npos) << r.err;
  }
  EXPECT_FALSE(testing::FileExists(dir.File("out.bvh")));
  EXPECT_FALSE(testing::FileExists(dir.File("out.cfg")));
}

TEST(AssimpRigBadInput, SpecialFilesAreRefusedBeforeAssimpReadsThem) {
  testing::TempDir dir;
  const std::string fifo = dir.File("pipe.fbx");
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  const std::string folder = dir.File("folder.dae");
  ASSERT_EQ(::mkdir(folder.c_str(), 0700), 0);
  for (const std::string& path : {fifo, folder}) {
    const testing::CliResult r = RunCli({"info", path});  // a FIFO would block a reader
    EXPECT_EQ(r.exit_code, 2) << r.err;
    EXPECT_NE(r.err.find(path), std::string::npos) << r.err;
  }
}

TEST_F(AssimpRig, FileWithoutASkinExitsTwo) {
  ScenePtr scene = CentimetreZUpDemoRig();
  ASSERT_TRUE(scene);
  for (unsigned m = 0; m < scene->mNumMeshes; ++m) {
    aiMesh* mesh = scene->mMeshes[m];
    for (unsigned b = 0; b < mesh->mNumBones; ++b) delete mesh->mBones[b];
    delete[] mesh->mBones;
    mesh->mBones = nullptr;
    mesh->mNumBones = 0;
  }
  const std::string path = rigs_->dir.File("no_skin.dae");
  testing::WriteFile(path, ExportToString(*scene, "collada"));
  const std::string out = rigs_->dir.File("no_skin_out.bvh");
  const testing::CliResult r = RunCli({"retarget", testing::SourcePath("datasets/walk_cmu31.bvh"), path, "-o", out});
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_NE(r.err.find(path), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("expected a skinned rig"), std::string::npos) << r.err;
  EXPECT_FALSE(testing::FileExists(out));
}

// Two characters in one file: the demo rig and a copy with every name prefixed "b_".
ScenePtr TwoCharacters() {
  ScenePtr first = CentimetreZUpDemoRig(), second = CentimetreZUpDemoRig();
  if (!first || !second) return nullptr;
  std::vector<aiNode*> stack = {second->mRootNode->mChildren[0]};
  while (!stack.empty()) {
    aiNode* n = stack.back();
    stack.pop_back();
    n->mName = aiString(std::string("b_") + n->mName.C_Str());
    for (unsigned k = 0; k < n->mNumMeshes; ++k) n->mMeshes[k] += first->mNumMeshes;
    for (unsigned c = 0; c < n->mNumChildren; ++c) stack.push_back(n->mChildren[c]);
  }
  aiNode* other = second->mRootNode->mChildren[0];
  other->mTransformation.a4 += 2;  // beside the first
  second->mRootNode->mChildren[0] = nullptr;
  second->mRootNode->mNumChildren = 0;
  aiNode* root = first->mRootNode;
  auto** children = new aiNode*[root->mNumChildren + 1];
  for (unsigned c = 0; c < root->mNumChildren; ++c) children[c] = root->mChildren[c];
  children[root->mNumChildren] = other;
  other->mParent = root;
  delete[] root->mChildren;
  root->mChildren = children;
  ++root->mNumChildren;
  auto** meshes = new aiMesh*[first->mNumMeshes + second->mNumMeshes];
  for (unsigned m = 0; m < first->mNumMeshes; ++m) meshes[m] = first->mMeshes[m];
  for (unsigned m = 0; m < second->mNumMeshes; ++m) {
    aiMesh* mesh = second->mMeshes[m];
    for (unsigned b = 0; b < mesh->mNumBones; ++b) {
      mesh->mBones[b]->mName = aiString(std::string("b_") + mesh->mBones[b]->mName.C_Str());
    }
    mesh->mName = aiString(std::string("b_") + mesh->mName.C_Str());
    meshes[first->mNumMeshes + m] = mesh;
    second->mMeshes[m] = nullptr;
  }
  delete[] first->mMeshes;
  first->mMeshes = meshes;
  first->mNumMeshes += second->mNumMeshes;
  second->mNumMeshes = 0;
  return first;
}

TEST_F(AssimpRig, SeveralSkinsAreListedAndPickedWithSkinN) {
  ScenePtr scene = TwoCharacters();
  ASSERT_TRUE(scene);
  const std::string path = rigs_->dir.File("two.dae");
  testing::WriteFile(path, ExportToString(*scene, "collada"));
  // Without --skin: exit 2, the file named, both skins listed.
  testing::CliResult r = RunCli({"info", path});
  EXPECT_EQ(r.exit_code, 2) << r.out;
  EXPECT_NE(r.err.find(path), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("skin 0:"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("skin 1:"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("--skin N"), std::string::npos) << r.err;
  // --skin 1: the second character, and info lists both.
  r = RunCli({"info", path, "--skin", "1"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("skin 0:"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("skin 1:"), std::string::npos) << r.out;
  Rig rig;
  RigLoadOptions options;
  options.skin = 1;
  ASSERT_TRUE(LoadRig(path, options, &rig).ok());
  EXPECT_GE(rig.skeleton.Find("b_pelvis"), 0);
  EXPECT_LT(rig.skeleton.Find("pelvis"), 0);
  options.skin = 0;
  ASSERT_TRUE(LoadRig(path, options, &rig).ok());
  EXPECT_GE(rig.skeleton.Find("pelvis"), 0);
  EXPECT_LT(rig.skeleton.Find("b_pelvis"), 0);
  // A skin that does not exist.
  r = RunCli({"info", path, "--skin", "2"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("--skin 2 does not exist"), std::string::npos) << r.err;
}

TEST(AssimpRigBadInput, OutputOntoAGltfRigIsRefusedBeforeAnythingIsWritten) {
  testing::TempDir dir;
  const std::string out = dir.File("walk.dae");
  const testing::CliResult r = RunCli({"retarget", testing::SourcePath("datasets/walk_cmu31.bvh"),
                                       testing::SourcePath("datasets/demo_rig.gltf"), "-o", out});
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_NE(r.err.find(out), std::string::npos) << r.err;
  EXPECT_FALSE(testing::FileExists(out));
  EXPECT_FALSE(testing::FileExists(dir.File("walk.cfg")));
}

TEST(AssimpFbxRepair, PutsBackTheNullRecordsAndLeavesAGoodFileAsItIs) {
  // Assimp's own reader refuses the binary writer's file as written, and reads it repaired.
  Assimp::Importer importer;
  const aiScene* read = importer.ReadFile(testing::SourcePath("datasets/demo_rig.gltf"), 0);
  ASSERT_NE(read, nullptr);
  const std::string written = ExportToString(*read, "fbx");
  Assimp::Importer broken;
  EXPECT_EQ(broken.ReadFileFromMemory(written.data(), written.size(), 0, "fbx"), nullptr)
      << "Assimp reads its binary FBX unrepaired: the workaround is no longer needed";
  std::string repaired, again;
  ASSERT_TRUE(app::RepairFbxNullRecords(written, &repaired).ok());
  Assimp::Importer fixed;
  const aiScene* scene = fixed.ReadFileFromMemory(repaired.data(), repaired.size(), 0, "fbx");
  ASSERT_NE(scene, nullptr) << fixed.GetErrorString();
  EXPECT_EQ(scene->mNumMeshes, read->mNumMeshes);
  ASSERT_TRUE(app::RepairFbxNullRecords(repaired, &again).ok());
  EXPECT_EQ(again, repaired);
  // Broken structure is an error, not a crash.
  std::string cut = repaired.substr(0, 200);
  std::string out;
  EXPECT_FALSE(app::RepairFbxNullRecords(cut, &out).ok());
  EXPECT_FALSE(app::RepairFbxNullRecords("not an fbx", &out).ok());
}

}  // namespace
}  // namespace bvhfit
