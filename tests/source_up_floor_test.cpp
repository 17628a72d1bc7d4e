// The source's up axis (--source-up, src/bvh_axes.h), the feet on the source's floor
// (--floor, tools/app/app.h FloorFromOption) and lengths through every ancestor's scale.
#include <algorithm>
#include <cmath>
#include <limits>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <tiny_gltf.h>

#include "cfg/apply.h"
#include "src/bvh_axes.h"
#include "src/gltf_model.h"
#include "src/rig_measure.h"
#include "tests/real_data.h"
#include "tests/test_util.h"
#include "tools/app/app.h"
#include "tools/app/app_solve.h"

namespace bvhfit {
namespace {

using testing::RunCli;
using testing::SharedDataset;

namespace data = testing::data;

RawBvh Read(const std::string& relative) {
  RawBvh bvh;
  const Status s = ReadBvhFile(SharedDataset(relative), BvhReadOptions{}, &bvh);
  EXPECT_TRUE(s.ok()) << s.message();
  return bvh;
}

TEST(SourceUp, ChangeBvhAxesRotatesTheWholeMotionExactly) {
  const RawBvh original = Read(data::kCmu);
  RawBvh turned = original;
  ASSERT_TRUE(ChangeBvhAxes(YUpFromZUp(), &turned).ok());
  const Mat3 u = YUpFromZUp();
  const Quat uq(u);
  std::vector<Transform> a, b;
  for (std::int64_t f : {std::int64_t{0}, original.num_frames / 2, original.num_frames - 1}) {
    BvhFrameWorld(original, f, &a);
    BvhFrameWorld(turned, f, &b);
    for (size_t j = 0; j < a.size(); ++j) {
      EXPECT_LT((b[j].translation - u * a[j].translation).norm(), 1e-9) << "frame " << f << " joint " << j;
      EXPECT_QUAT_NEAR(b[j].rotation, uq * a[j].rotation * uq.conjugate(), 1e-9);
    }
  }
  // Not a signed permutation, or a mirror: refused, nothing changed.
  RawBvh kept = original;
  EXPECT_FALSE(ChangeBvhAxes(RotY(0.3).toRotationMatrix(), &kept).ok());
  EXPECT_FALSE(ChangeBvhAxes(Vec3(-1, 1, 1).asDiagonal(), &kept).ok());
  EXPECT_EQ(kept.values, original.values);
}

TEST(SourceUp, AutoTurnsOnlyAZUpSource) {
  RawBvh walk = Read(data::kZUpWalk);
  ASSERT_EQ(GuessBvhUpAxis(walk).Name(), "+Z");
  std::string note;
  ASSERT_TRUE(ApplySourceUp("auto", &walk, &note).ok());
  EXPECT_EQ(GuessBvhUpAxis(walk).Name(), "+Y") << note;
  EXPECT_NE(note.find("+Z"), std::string::npos) << note;

  const RawBvh cmu = Read(data::kCmu);
  RawBvh kept = cmu;
  ASSERT_TRUE(ApplySourceUp("auto", &kept, &note).ok());
  EXPECT_EQ(kept.values, cmu.values) << note;
  ASSERT_TRUE(ApplySourceUp("z", &kept, &note).ok());  // forced: turned even though Y-up
  EXPECT_NE(kept.values, cmu.values);
  EXPECT_FALSE(ApplySourceUp("x", &kept, &note).ok());
}

// `--target-up z` names what auto finds on a Z-up rig, so both must give the same C: on a
// Z-up BVH target the inverse of --source-up z's turn (a clip walking +Z keeps walking +Z;
// Torque's C there turned it 180 deg about up), on a Torque shape or Assimp rig Torque's C.
TEST(TargetUp, NamingZGivesWhatAutoFindsOnAZUpBvhTarget) {
  Rig zup_bvh;
  ASSERT_TRUE(LoadRig(SharedDataset(data::kZUpWalk), RigLoadOptions{}, &zup_bvh).ok());
  Mat3 named, found;
  std::string note;
  ASSERT_TRUE(app::TargetAxesFromOption("z", zup_bvh, &named, &note).ok());
  ASSERT_TRUE(app::TargetAxesFromOption("auto", zup_bvh, &found, &note).ok());
  EXPECT_TRUE(named.isApprox(found, 1e-15)) << note;
  // Worked out by hand: forward +Z goes to -Y, up +Y to +Z (three.js and Blender view a
  // Z-up BVH turned -90 deg about X, which takes -Y back to +Z).
  EXPECT_TRUE((named * Vec3::UnitZ()).isApprox(-Vec3::UnitY(), 1e-15)) << named;
  EXPECT_TRUE((named * Vec3::UnitY()).isApprox(Vec3::UnitZ(), 1e-15)) << named;
  EXPECT_FALSE(named.isApprox(TorqueZUpFromYUp(), 1e-6));
}

// The world position of every joint of a written .bvh, per frame, by name.
struct Played {
  RawBvh bvh;
  Skeleton skeleton;
  int Find(const std::string& name) const { return skeleton.Find(name); }
  std::vector<Transform> World(std::int64_t f) const {
    std::vector<Transform> local, world;
    BvhFrameLocal(bvh, f, &local);
    LocalToWorld(skeleton, local, &world);
    return world;
  }
};

Played ReadOutput(const std::string& path) {
  Played p;
  BvhReadOptions options;
  options.position_mode = PositionMode::kReplace;
  const Status s = ReadBvhFile(path, options, &p.bvh);
  EXPECT_TRUE(s.ok()) << s.message();
  p.skeleton = BvhSkeleton(p.bvh);
  return p;
}

// The target names of two mapped roles, from `bvhfit map --json`.
std::pair<std::string, std::string> RoleTargets(const std::string& source, const std::string& target,
                                                const std::string& a, const std::string& b) {
  const testing::CliResult map = RunCli({"map", source, target, "--json"});
  EXPECT_EQ(map.exit_code, 0) << map.err;
  const nlohmann::json j = nlohmann::json::parse(map.out);
  std::pair<std::string, std::string> out;
  for (const nlohmann::json& p : j["pairs"]) {
    if (p["role"] == a) out.first = p["target_name"];
    if (p["role"] == b) out.second = p["target_name"];
  }
  return out;
}

TEST(SourceUp, ZUpWalkOntoRobotStandsUpright) {
  // Before --source-up the robot lay on its back: hips -> neck 98-102 degrees from +Y.
  testing::TempDir dir;
  const std::string source = SharedDataset(data::kZUpWalk), target = SharedDataset(data::kRobot);
  const std::string out = dir.File("walk.bvh");
  const testing::CliResult r = RunCli({"retarget", source, target, "-o", out});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("source up: --source-up auto: +Z"), std::string::npos) << r.out;
  const auto [hips_name, neck_name] = RoleTargets(source, target, "Hips", "Neck");
  const Played played = ReadOutput(out);
  const int hips = played.Find(hips_name), neck = played.Find(neck_name);
  ASSERT_GE(hips, 0) << hips_name;
  ASSERT_GE(neck, 0) << neck_name;
  double worst = 0;
  for (std::int64_t f = 0; f < played.bvh.num_frames; f += 5) {
    const std::vector<Transform> w = played.World(f);
    worst = std::max(worst, RadToDeg(DirectionAngle(w[neck].translation - w[hips].translation, Vec3::UnitY())));
  }
  EXPECT_LT(worst, 15.0);
  // Forcing y reproduces the old result: the check above can fail.
  const testing::CliResult lying = RunCli({"retarget", source, target, "-o", dir.File("lying.bvh"), "--source-up", "y"});
  ASSERT_EQ(lying.exit_code, 0) << lying.err;
  const Played flat = ReadOutput(dir.File("lying.bvh"));
  const std::vector<Transform> w = flat.World(0);
  EXPECT_GT(RadToDeg(DirectionAngle(w[neck].translation - w[hips].translation, Vec3::UnitY())), 60.0);
}

// The lowest POSITION of every mesh skinned by `skin`, read with tinygltf here, placed by
// a bind space that is a pure translation (girl: Armature at +0.62 Y).
double LowestVertexY(const std::string& path, int skin, const Vec3& bind_translation) {
  tinygltf::Model model;
  EXPECT_TRUE(LoadGltfModel(path, &model).ok());
  double lowest = std::numeric_limits<double>::infinity();
  for (const tinygltf::Node& node : model.nodes) {
    if (node.skin != skin || node.mesh < 0) continue;
    for (const tinygltf::Primitive& p : model.meshes[node.mesh].primitives) {
      const tinygltf::Accessor& a = model.accessors[p.attributes.at("POSITION")];
      lowest = std::min(lowest, a.minValues[1] + bind_translation.y());
    }
  }
  return lowest;
}

TEST(Floor, RestFloorIsTheLowestSkinnedVertex) {
  const std::string path = SharedDataset("gltf/raylib_cc0/girl.glb");
  Rig girl;
  ASSERT_TRUE(LoadRig(path, RigLoadOptions{}, &girl).ok());
  const int armature = girl.skeleton.Find("Armature");
  ASSERT_GE(armature, 0);
  ASSERT_LT(AngleBetween(girl.skeleton.rest_local[armature].rotation, Quat::Identity()), 1e-9);
  std::string what;
  const double floor = RestFloorHeight(girl, Vec3::UnitY(), &what);
  EXPECT_NEAR(floor, LowestVertexY(path, girl.skin, girl.skeleton.rest_local[armature].translation), 1e-6) << what;
  // The body's lowest joint (the pelvis subtree's) sits above the soles: a joint floor
  // would sink the feet.
  const int pelvis = FindPelvis(girl.skeleton);
  const std::vector<Transform> rest = RestWorld(girl.skeleton);
  double lowest_body_joint = std::numeric_limits<double>::infinity();
  for (int j = 0; j < girl.skeleton.size(); ++j) {
    bool body = false;
    for (int a = j; a != kNoParent && !body; a = girl.skeleton.parents[a]) body = a == pelvis;
    if (body) lowest_body_joint = std::min(lowest_body_joint, rest[j].translation.y());
  }
  EXPECT_LT(floor, lowest_body_joint - 1e-3);
}

// Applies solved.cfg to the source with `floor`; the target root node's world height in
// the source's standing frame above the target's rest floor, and the scaled source root
// height above the source's lowest joint in that frame.
struct FloorFigures {
  double target_root_above_floor = 0, scaled_source_root_above_floor = 0, offset = 0;
};

FloorFigures Figures(const app::SolvedPair& solved, const std::string& floor) {
  ApplyOptions apply;
  apply.target_from_source_axes = solved.options.target_from_source_axes;
  apply.scale = solved.options.scale;
  std::string note;
  EXPECT_TRUE(app::FloorFromOption(floor, solved.source, solved.rig, solved.cfg, &apply, &note).ok());
  std::string why;
  const std::int64_t frame = std::max<std::int64_t>(0, ChooseReferenceFrame(solved.source, solved.mapping, &why));
  std::vector<Transform> local, world, source_world;
  ApplyFrame(solved.source, solved.rig, solved.cfg, apply, frame, &local);
  LocalToWorld(solved.rig.skeleton, local, &world);
  BvhFrameWorld(solved.source, frame, &source_world);
  const int target_root = RootTranslationNode(solved.source, solved.cfg, apply);
  int source_root = -1;
  for (const CfgLine& l : solved.cfg.lines) {
    if (l.target == target_root) source_root = l.source;
  }
  EXPECT_GE(source_root, 0);
  const Vec3 up = GuessUpAxis(solved.rig.skeleton);
  FloorFigures out;
  out.target_root_above_floor = world[target_root].translation.dot(up) - RestFloorHeight(solved.rig, up);
  out.scaled_source_root_above_floor =
      apply.scale * (source_world[source_root].translation.y() -
                     LowestJointHeight(BvhSkeleton(solved.source), source_world, Vec3::UnitY()));
  out.offset = apply.root_offset.norm();
  return out;
}

TEST(Floor, TargetFeetStandWhereTheSourcesStand) {
  // Bandai -> CesiumMan sank 0.30 leg lengths with the plain scaled root: the scaled
  // source hips stand lower above the source's feet than CesiumMan's hips above its soles.
  app::SolveArgs args;
  args.source = SharedDataset(data::kBandaiWalk);
  args.target = SharedDataset(data::kCesium);
  args.source_pose = "auto";
  app::SolvedPair solved;
  ASSERT_TRUE(app::LoadAndSolve(args, &solved).ok());
  const double leg = EstimateLegLength(solved.rig.skeleton, GuessUpAxis(solved.rig.skeleton));
  ASSERT_GT(leg, 0);
  const FloorFigures plain = Figures(solved, "none");
  const FloorFigures corrected = Figures(solved, "source");
  EXPECT_EQ(plain.offset, 0.0);
  // With the plain root the target root in the standing frame sits at the scaled source
  // height plus the target's own rest-height mismatch; corrected, it sits at its own rest
  // height above its floor, so the feet touch it.
  const double rest_height = RestWorld(solved.rig.skeleton)[RootTranslationNode(solved.source, solved.cfg, ApplyOptions{})]
                                 .translation.dot(GuessUpAxis(solved.rig.skeleton)) -
                             RestFloorHeight(solved.rig, GuessUpAxis(solved.rig.skeleton));
  std::printf("  CesiumMan root above its floor in the standing frame: plain %.4f, corrected %.4f, rest %.4f "
              "(leg %.4f)\n", plain.target_root_above_floor, corrected.target_root_above_floor, rest_height, leg);
  // The Bandai source stands on its ground (y = 0) in that frame, so corrected the target
  // root is its own rest height above its floor (feet on it), and plainly it is not.
  EXPECT_GT(std::abs(plain.target_root_above_floor - rest_height), 0.05 * leg);
  EXPECT_NEAR(corrected.target_root_above_floor, rest_height, 0.03 * leg);
  EXPECT_GT(corrected.offset, 0.0);
}

// `path` rewritten in the layout FBX converters and Mixamo produce: the scene root carries
// scale 0.01 and everything below it is in centimetres (translations, inverse bind
// matrices and vertices x100), so the figure in world space is unchanged.
void WriteCentimetreLayout(const std::string& path, const std::string& out) {
  tinygltf::Model m;
  ASSERT_TRUE(LoadGltfModel(path, &m).ok());
  const int root = m.scenes[std::max(0, m.defaultScene)].nodes[0];
  tinygltf::Node& r = m.nodes[root];
  if (r.matrix.size() == 16) {
    for (int k = 0; k < 12; ++k) r.matrix[k] *= 0.01;
  } else {
    r.scale = {0.01, 0.01, 0.01};
  }
  for (size_t i = 0; i < m.nodes.size(); ++i) {
    if (static_cast<int>(i) == root) continue;
    for (double& t : m.nodes[i].translation) t *= 100;
    ASSERT_TRUE(m.nodes[i].matrix.empty());
  }
  auto floats = [&](int accessor, int* count, int* stride) {
    const tinygltf::Accessor& a = m.accessors[accessor];
    const tinygltf::BufferView& v = m.bufferViews[a.bufferView];
    *count = static_cast<int>(a.count);
    *stride = v.byteStride ? static_cast<int>(v.byteStride / 4) : (a.type == TINYGLTF_TYPE_MAT4 ? 16 : 3);
    return reinterpret_cast<float*>(m.buffers[v.buffer].data.data() + v.byteOffset + a.byteOffset);
  };
  int count = 0, stride = 0;
  for (const tinygltf::Skin& skin : m.skins) {
    float* ibm = floats(skin.inverseBindMatrices, &count, &stride);
    for (int k = 0; k < count; ++k) {
      for (int e = 0; e < 12; ++e) ibm[k * stride + e] *= 0.01f;  // IBM * S(0.01): columns 0..2
    }
  }
  std::vector<int> done;
  for (tinygltf::Mesh& mesh : m.meshes) {
    for (tinygltf::Primitive& p : mesh.primitives) {
      const int a = p.attributes.at("POSITION");
      if (std::find(done.begin(), done.end(), a) != done.end()) continue;
      done.push_back(a);
      float* v = floats(a, &count, &stride);
      for (int k = 0; k < count * stride; ++k) v[k] *= 100;
      for (double& x : m.accessors[a].minValues) x *= 100;
      for (double& x : m.accessors[a].maxValues) x *= 100;
    }
  }
  ASSERT_TRUE(SaveGltfModel(m, out).ok());
}

TEST(Scale, LengthsGoThroughEveryAncestorsScale) {
  testing::TempDir dir;
  const std::string original = SharedDataset(data::kCesium), centimetres = dir.File("cesium_cm.gltf");
  WriteCentimetreLayout(original, centimetres);
  const RawBvh source = Read(data::kCmu);
  for (RestSource rest : {RestSource::kBind, RestSource::kNode}) {
    RigLoadOptions options;
    options.rest = rest;
    Rig a, b;
    ASSERT_TRUE(LoadRig(original, options, &a).ok());
    ASSERT_TRUE(LoadRig(centimetres, options, &b).ok());
    double scale_a = 0, scale_b = 0;
    std::string note_a, note_b;
    ASSERT_TRUE(app::ScaleFromOption("auto", source, a, &scale_a, &note_a).ok());
    ASSERT_TRUE(app::ScaleFromOption("auto", source, b, &scale_b, &note_b).ok());
    EXPECT_NEAR(scale_b, scale_a, 1e-5 * scale_a) << note_a << " / " << note_b;
    const Vec3 up = GuessUpAxis(a.skeleton);
    EXPECT_NEAR(RestFloorHeight(b, up), RestFloorHeight(a, up), 1e-4);
  }
}

}  // namespace
}  // namespace bvhfit
