// Torque .dts shapes as targets (src/rig_dts.h): .dts files made by the test-side writer
// (tests/dts_writer.h, the engine's layout) from the shared glTF rigs' skeletons load with
// Torque's names, the same parents and world rest; retargeting onto them gives the cfg of
// the glTF; DSQ written against them lands every track on its node; bad files exit 2.
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "cfg/apply.h"
#include "cfg/cfg.h"
#include "src/rig.h"
#include "src/rig_dts.h"
#include "src/rig_measure.h"
#include "src/torque_names.h"
#include "tests/dsq_engine.h"
#include "tests/dsq_reader.h"
#include "tests/dts_writer.h"
#include "tests/rig_motion.h"
#include "tests/test_util.h"
#include "tools/app/output.h"

namespace bvhfit {
namespace {

using testing::DtsNodesOfRig;
using testing::DtsWriterNode;
using testing::ReadFile;
using testing::RigSize;
using testing::RunCli;
using testing::SharedDataset;
using testing::TempDir;
using testing::WriteDtsBytes;
using testing::WriteFile;

// Unnamed nodes (CesiumMan: nodes[i]), case-insensitive duplicates (RobotExpressive:
// TorsoB), a scaled armature (girl), a bind rest unlike the node TRS (Wizard).
const char* const kGltfRigs[] = {
    "gltf/khronos_cesium/CesiumMan_embedded.gltf", "gltf/quaternius_cc0/RobotExpressive_robot.glb",
    "gltf/raylib_cc0/girl.glb", "gltf/quaternius_cc0/Wizard.glb", "gltf/fox_bevy/Fox.glb",
    "datasets/demo_rig.gltf",  // the project's generated rig (bvhfit-gen rig)
};

// A glTF rig and the .dts of its skeleton (Torque's names, the rig's rest).
struct DtsOfGltf {
  Rig gltf;
  std::vector<DtsWriterNode> nodes;
  std::string dts_path;
};
// `relative`: under ../shared/datasets, or "datasets/..." for the project's generated rigs.
std::string RigPath(const std::string& relative) {
  return relative.rfind("datasets/", 0) == 0 ? testing::SourcePath(relative) : SharedDataset(relative);
}
bool MakeDts(const std::string& relative, const TempDir& dir, DtsOfGltf* out, int version = 24) {
  const std::string path = RigPath(relative);
  const Status s = LoadRig(path, RigLoadOptions{}, &out->gltf);
  EXPECT_TRUE(s.ok()) << s.message();
  if (!s.ok()) return false;
  const Status n = DtsNodesOfRig(out->gltf, &out->nodes);
  EXPECT_TRUE(n.ok()) << n.message();
  out->dts_path = dir.File(std::filesystem::path(path).stem().string() + ".dts");
  WriteFile(out->dts_path, WriteDtsBytes(out->nodes, version));
  return n.ok();
}

TEST(DtsRig, GltfSkeletonAsDtsLoadsWithTorqueNamesParentsAndWorldRest) {
  for (int version : {24, 26}) {
    for (const char* relative : kGltfRigs) {
      SCOPED_TRACE(std::string(relative) + " v" + std::to_string(version));
      TempDir dir;
      DtsOfGltf made;
      ASSERT_TRUE(MakeDts(relative, dir, &made, version));
      Rig dts;
      const Status s = LoadRig(made.dts_path, RigLoadOptions{}, &dts);
      ASSERT_TRUE(s.ok()) << s.message();
      EXPECT_EQ(dts.format, "dts");
      ASSERT_EQ(dts.skeleton.size(), made.gltf.skeleton.size());
      TorqueShape shape;
      ASSERT_TRUE(TorqueShapeOfRig(made.gltf, &shape).ok());
      const std::vector<Vec3> want = RestWorldPositions(made.gltf.skeleton);
      const std::vector<Vec3> got = RestWorldPositions(dts.skeleton);
      const double size = RigSize(made.gltf.skeleton);
      double worst = 0;
      for (int j = 0; j < dts.skeleton.size(); ++j) worst = std::max(worst, (got[j] - want[j]).norm() / size);
      std::printf("%s v%d: %d nodes, worst rest world error %.2e of the rig's size\n", relative, version,
                  dts.skeleton.size(), worst);
      for (int j = 0; j < dts.skeleton.size(); ++j) {
        EXPECT_EQ(dts.skeleton.names[j], shape.nodes[shape.node_of_rig[j]].name) << j;
        EXPECT_EQ(dts.skeleton.parents[j], made.gltf.skeleton.parents[j]) << j;
        EXPECT_LE((got[j] - want[j]).norm(), 1e-3 * size) << dts.skeleton.names[j];
      }
      // The .dts is its own Torque shape: the DSQ names are the file's names.
      TorqueShape dts_shape;
      ASSERT_TRUE(TorqueShapeOfRig(dts, &dts_shape).ok());
      ASSERT_EQ(dts_shape.nodes.size(), static_cast<size_t>(dts.skeleton.size()));
      for (int j = 0; j < dts.skeleton.size(); ++j) EXPECT_EQ(dts_shape.nodes[j].name, dts.skeleton.names[j]);
    }
  }
}

// Every prefix of the shape data and a corruption of every header/guard dword: an error
// naming the file, never a crash.
TEST(DtsRig, TruncatedAndCorruptShapesAreRefused) {
  std::vector<DtsWriterNode> nodes = {{"Root", -1, Transform{}},
                                      {"Hip", 0, Transform{Quat(Eigen::AngleAxisd(0.3, Vec3::UnitX())), Vec3(0, 0, 1)}},
                                      {"Leg", 1, Transform{Quat::Identity(), Vec3(0, 0, -0.5)}}};
  const std::string bytes = WriteDtsBytes(nodes);
  DtsSkeleton ok;
  ASSERT_TRUE(ParseDtsSkeleton(bytes, "good.dts", &ok).ok());
  ASSERT_EQ(ok.names, (std::vector<std::string>{"Root", "Hip", "Leg"}));
  EXPECT_EQ(ok.parents, (std::vector<int>{kNoParent, 0, 1}));
  // Every prefix, the sequence count and material list header (the last 9 bytes) included.
  const size_t shape_end = bytes.size() - 9;
  for (size_t n = 0; n < bytes.size(); ++n) {
    DtsSkeleton out;
    const Status s = ParseDtsSkeleton(std::string_view(bytes.data(), n), "cut.dts", &out);
    EXPECT_FALSE(s.ok()) << "prefix of " << n << " bytes parsed";
    EXPECT_NE(s.message().find("cut.dts"), std::string::npos) << s.message();
  }
  int refused = 0;
  for (size_t i = 0; i + 4 <= shape_end; i += 4) {
    std::string bad = bytes;
    bad[i] = static_cast<char>(bad[i] ^ 0x5A);
    DtsSkeleton out;
    const Status s = ParseDtsSkeleton(bad, "bad.dts", &out);
    if (!s.ok()) {
      ++refused;
      EXPECT_NE(s.message().find("bad.dts"), std::string::npos) << s.message();
    }
  }
  EXPECT_GT(refused, 0);
  // A parent after its node, a name index out of range, a guard off by one.
  auto dword_of = [&](int value_index) { return 16 + 4 * value_index; };
  const int counts = 19, bounds = 11;
  const int node1_parent = counts + 1 + bounds + 1 + 5 + 1;  // 32-bit value index of node 1's parent
  for (std::pair<int, std::int32_t> change : {std::pair<int, std::int32_t>{node1_parent, 2},
                                              std::pair<int, std::int32_t>{node1_parent - 1, 7},
                                              std::pair<int, std::int32_t>{counts, 5}}) {
    std::string bad = bytes;
    for (int k = 0; k < 4; ++k) bad[dword_of(change.first) + k] = static_cast<char>((change.second >> (8 * k)) & 0xFF);
    DtsSkeleton out;
    const Status s = ParseDtsSkeleton(bad, "bad.dts", &out);
    EXPECT_FALSE(s.ok()) << change.first;
    EXPECT_NE(s.message().find("bad.dts"), std::string::npos) << s.message();
  }
}

// Names are found from the end of the 8-bit stream, past mesh data the reader skips: the
// byte before the first name must be the guard before the names, and where that byte
// value also occurs in the first name the file is refused, never misread.
TEST(DtsRig, NamesAfterMeshDataAreFoundOrTheFileIsRefused) {
  std::vector<DtsWriterNode> nodes = {{"Root", -1, Transform{}}, {"Hip", 0, Transform{Quat::Identity(), Vec3(0, 0, 1)}}};
  testing::DtsFakeMeshes meshes;
  meshes.bytes8 = {0, 'x', 'A', 0, 'R', 'o', 'o', 't', 7};
  DtsSkeleton out;
  Status s = ParseDtsSkeleton(WriteDtsBytes(nodes, 24, meshes), "meshes.dts", &out);
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_EQ(out.names, (std::vector<std::string>{"Root", "Hip"}));
  // 50 mesh guards make the guard before the names 65 = 'A'.
  meshes.guards = 50;
  s = ParseDtsSkeleton(WriteDtsBytes(nodes, 24, meshes), "meshes.dts", &out);
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_EQ(out.names, (std::vector<std::string>{"Root", "Hip"}));
  nodes[0].name = "Armature";  // holds 'A'
  s = ParseDtsSkeleton(WriteDtsBytes(nodes, 24, meshes), "meshes.dts", &out);
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("meshes.dts"), std::string::npos) << s.message();
  EXPECT_NE(s.message().find("before the first name"), std::string::npos) << s.message();
}

TEST(DtsRig, CliRefusesBadDtsWithExit2) {
  TempDir dir;
  std::vector<DtsWriterNode> nodes = {{"Root", -1, Transform{}}, {"Hip", 0, Transform{Quat::Identity(), Vec3(0, 0, 1)}}};
  const std::string bytes = WriteDtsBytes(nodes);
  WriteFile(dir.File("good.dts"), bytes);
  WriteFile(dir.File("cut.dts"), bytes.substr(0, bytes.size() / 2));
  std::string newer = bytes;
  newer[0] = 29;
  WriteFile(dir.File("newer.dts"), newer);
  const testing::CliResult good = RunCli({"info", dir.File("good.dts")});
  EXPECT_EQ(good.exit_code, 0) << good.err;
  EXPECT_NE(good.out.find("Hip"), std::string::npos) << good.out;
  for (const char* name : {"cut.dts", "newer.dts"}) {
    const testing::CliResult r = RunCli({"info", dir.File(name)});
    EXPECT_EQ(r.exit_code, 2) << name;
    EXPECT_NE(r.err.find(name), std::string::npos) << r.err;
  }
}

// The cfg retarget writes onto the .dts is the glTF's (same target indices, same
// rotations up to the Quat16 / float32 rounding of the file).
TEST(DtsRig, RetargetOntoDtsGivesTheGltfCfg) {
  const std::string source = SharedDataset("bvh/assimp_cmu/01_01.bvh");
  for (const char* relative : {"gltf/raylib_cc0/girl.glb", "gltf/quaternius_cc0/Wizard.glb", "datasets/demo_rig.gltf"}) {
    SCOPED_TRACE(relative);
    TempDir dir;
    DtsOfGltf made;
    ASSERT_TRUE(MakeDts(relative, dir, &made));
    const testing::CliResult a =
        RunCli({"retarget", source, RigPath(relative), "-o", dir.File("on_gltf.bvh"), "--target-up", "y"});
    ASSERT_EQ(a.exit_code, 0) << a.err;
    const testing::CliResult b =
        RunCli({"retarget", source, made.dts_path, "-o", dir.File("on_dts.dsq"), "--target-up", "y"});
    ASSERT_EQ(b.exit_code, 0) << b.err;
    Cfg cfg_gltf, cfg_dts;
    ASSERT_TRUE(ReadCfgFile(dir.File("on_gltf.cfg"), &cfg_gltf).ok());
    ASSERT_TRUE(ReadCfgFile(dir.File("on_dts.cfg"), &cfg_dts).ok());
    ASSERT_EQ(cfg_gltf.lines.size(), cfg_dts.lines.size());
    ASSERT_FALSE(cfg_gltf.lines.empty());
    double worst = 0;
    for (size_t i = 0; i < cfg_gltf.lines.size() && i < cfg_dts.lines.size(); ++i) {
      worst = std::max({worst, (cfg_gltf.lines[i].Pose() - cfg_dts.lines[i].Pose()).norm(),
                        (cfg_gltf.lines[i].Fix() - cfg_dts.lines[i].Fix()).norm()});
    }
    std::printf("%s: %zu cfg lines, worst |matrix difference| %.2e\n", relative, cfg_gltf.lines.size(), worst);
    for (size_t i = 0; i < cfg_gltf.lines.size(); ++i) {
      const CfgLine& g = cfg_gltf.lines[i];
      const CfgLine& d = cfg_dts.lines[i];
      EXPECT_EQ(g.source, d.source) << i;
      EXPECT_EQ(g.target, d.target) << i;
      EXPECT_LE((g.Pose() - d.Pose()).norm(), 2e-3) << i;
      EXPECT_LE((g.Fix() - d.Fix()).norm(), 2e-3) << i;
    }
  }
}

// The other commands take a .dts target as they take a glTF one.
TEST(DtsRig, MapSolveCheckTakeADtsTarget) {
  TempDir dir;
  DtsOfGltf made;
  ASSERT_TRUE(MakeDts("datasets/demo_rig.gltf", dir, &made));
  const std::string source = testing::SourcePath("datasets/walk_cmu31.bvh");
  const testing::CliResult map = RunCli({"map", source, made.dts_path});
  EXPECT_EQ(map.exit_code, 0) << map.err;
  const testing::CliResult solve = RunCli({"solve", source, made.dts_path, "-o", dir.File("walk.cfg")});
  ASSERT_EQ(solve.exit_code, 0) << solve.err;
  const testing::CliResult check = RunCli({"check", source, made.dts_path, "--cfg", dir.File("walk.cfg")});
  EXPECT_EQ(check.exit_code, 0) << check.err << check.out;
  for (const char* out : {"walk.bvh", "walk.dsq"}) {
    const testing::CliResult apply = RunCli({"apply", source, made.dts_path, "--cfg", dir.File("walk.cfg"), "-o", dir.File(out)});
    EXPECT_EQ(apply.exit_code, 0) << out << apply.err;
    EXPECT_TRUE(testing::FileExists(dir.File(out))) << out;
  }
  const testing::CliResult glb = RunCli({"apply", source, made.dts_path, "--cfg", dir.File("walk.cfg"), "-o", dir.File("walk.glb")});
  EXPECT_EQ(glb.exit_code, 2);  // glTF output adds to a glTF target
  const testing::CliResult names = RunCli({"info", "--torque-names", made.dts_path});
  EXPECT_EQ(names.exit_code, 0) << names.err;
  for (const DtsWriterNode& node : made.nodes) EXPECT_NE(names.out.find(node.name), std::string::npos) << node.name;
}

// A DSQ written against the .dts, imported with the .dts file's own nodes (names from the
// writer's list, not the reader): every track on its node, the motion's world pose.
TEST(DtsRig, DsqAgainstDtsPutsEveryTrackOnItsNode) {
  for (const char* relative : kGltfRigs) {
    SCOPED_TRACE(relative);
    TempDir dir;
    DtsOfGltf made;
    ASSERT_TRUE(MakeDts(relative, dir, &made));
    Rig rig;
    ASSERT_TRUE(LoadRig(made.dts_path, RigLoadOptions{}, &rig).ok());
    std::mt19937 rng(11);
    std::normal_distribution<double> n(0, 1);
    const double size = RigSize(rig.skeleton);
    TargetMotion m;
    m.num_nodes = rig.skeleton.size();
    m.num_frames = 4;
    m.frame_time_s = 1.0 / 30;
    m.translation_node = 0;
    for (int f = 0; f < m.num_frames; ++f) {
      for (int j = 0; j < m.num_nodes; ++j) {
        Transform t = rig.skeleton.rest_local[j];
        t.rotation = (t.rotation * Quat(Eigen::AngleAxisd(0.6 * n(rng), Vec3(n(rng), n(rng), n(rng)).normalized())))
                         .normalized();
        if (j == 0) t.translation += 0.2 * size * Vec3(n(rng), n(rng), n(rng));
        m.local.push_back(t);
      }
    }
    const std::string out = dir.File("clip.dsq");
    const Status s = app::WriteTargetMotion(out, rig, m, "clip");
    ASSERT_TRUE(s.ok()) << s.message();
    testing::DsqFile dsq;
    ASSERT_TRUE(testing::ReadDsq(ReadFile(out), &dsq));
    EXPECT_EQ(dsq.version, 24);
    std::vector<testing::EngineNode> shape;
    for (const DtsWriterNode& node : made.nodes) {
      testing::EngineNode e;
      e.name = node.name;
      e.parent = node.parent;
      e.default_local = node.local;
      shape.push_back(e);
    }
    // Node order is the shape's (what TGE needs).
    ASSERT_EQ(dsq.node_names.size(), shape.size());
    for (size_t i = 0; i < shape.size(); ++i) EXPECT_EQ(dsq.node_names[i], shape[i].name) << i;
    double worst = 0;
    for (int k = 0; k < m.num_frames; ++k) {
      std::vector<std::string> unmapped;
      const std::vector<Transform> world = testing::EngineWorldAtKeyframe(shape, dsq, k, &unmapped);
      EXPECT_TRUE(unmapped.empty());
      std::vector<Transform> want;
      const std::vector<Transform> frame(m.local.begin() + k * m.num_nodes, m.local.begin() + (k + 1) * m.num_nodes);
      LocalToWorld(rig.skeleton, frame, &want);
      for (int j = 0; j < m.num_nodes; ++j) {
        EXPECT_LE((world[j].translation - want[j].translation).norm(), 1e-3 * size) << shape[j].name << " key " << k;
        worst = std::max(worst, (world[j].translation - want[j].translation).norm() / size);
      }
    }
    std::printf("%s: DSQ on the .dts, worst world error %.2e of the rig's size\n", relative, worst);
  }
}

// --torque tge and t3d write the same file; anything else exits 2 naming the option.
TEST(DtsRig, TorqueOptionWritesTheSameDsqForBothEnginesAndRefusesOthers) {
  TempDir dir;
  DtsOfGltf made;
  ASSERT_TRUE(MakeDts("gltf/raylib_cc0/girl.glb", dir, &made));
  const std::string source = SharedDataset("bvh/biovision_classic/example1.bvh");
  const testing::CliResult tge =
      RunCli({"retarget", source, made.dts_path, "-o", dir.File("tge.dsq"), "--torque", "tge"});
  ASSERT_EQ(tge.exit_code, 0) << tge.err;
  const testing::CliResult t3d = RunCli({"apply", source, made.dts_path, "--cfg", dir.File("tge.cfg"), "-o",
                                         dir.File("t3d.dsq"), "--torque", "t3d"});
  ASSERT_EQ(t3d.exit_code, 0) << t3d.err;
  const testing::CliResult tge_apply = RunCli({"apply", source, made.dts_path, "--cfg", dir.File("tge.cfg"), "-o",
                                               dir.File("tge_apply.dsq"), "--torque", "tge"});
  ASSERT_EQ(tge_apply.exit_code, 0) << tge_apply.err;
  EXPECT_EQ(ReadFile(dir.File("t3d.dsq")), ReadFile(dir.File("tge_apply.dsq")));
  for (const std::vector<std::string>& args :
       {std::vector<std::string>{"apply", source, made.dts_path, "--cfg", dir.File("tge.cfg"), "-o", dir.File("x.dsq"),
                                 "--torque", "tse2"},
        std::vector<std::string>{"retarget", source, made.dts_path, "-o", dir.File("y.dsq"), "--torque", "T3D "},
        std::vector<std::string>{"batch", source, "--target", made.dts_path, "-o", dir.File("out"), "--format", "dsq",
                                 "--torque", "unity"}}) {
    const testing::CliResult r = RunCli(args);
    EXPECT_EQ(r.exit_code, 2) << args[0];
    EXPECT_NE(r.err.find("--torque"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("expected tge"), std::string::npos) << r.err;
    EXPECT_FALSE(testing::FileExists(dir.File("x.dsq")));
    EXPECT_FALSE(testing::FileExists(dir.File("y.dsq")));
  }
}

}  // namespace
}  // namespace bvhfit
