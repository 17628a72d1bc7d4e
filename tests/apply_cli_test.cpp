// `bvhfit apply` end to end: real files in, outputs read back; bad input exits 2 and
// writes nothing.
#include <gtest/gtest.h>

#include "cfg/cfg.h"
#include "src/bvh.h"
#include "src/rig.h"
#include "tests/test_util.h"

namespace bvhfit {
namespace {

using testing::RunCli;
using testing::SharedDataset;
using testing::TempDir;

std::string IdentityCfg(int joints) {
  std::string text = "# identity\n";
  for (int j = 0; j < joints; ++j) text += std::to_string(j) + ";" + std::to_string(j) + ";(0,0,0);(0,0,0);(0,0,0);(0,0,0);\n";
  return text;
}

TEST(ApplyCli, BvhOntoItsOwnSkeletonGivesBackTheMotion) {
  TempDir dir;
  const std::string source = SharedDataset("bvh/makehuman_cmu/10_01_cmu_biovision_style.bvh");
  RawBvh bvh;
  ASSERT_TRUE(ReadBvhFile(source, BvhReadOptions{}, &bvh).ok());
  testing::WriteFile(dir.File("id.cfg"), IdentityCfg(bvh.num_joints()));
  const std::string out = dir.File("out.bvh");
  const testing::CliResult r = RunCli({"apply", source, source, "--cfg", dir.File("id.cfg"), "-o", out});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  // Same skeleton: auto up is Y (identity C) and auto scale is exactly the leg ratio 1.
  EXPECT_NE(r.out.find("scale = 1 "), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("C = [[1,0,0],[0,1,0],[0,0,1]]"), std::string::npos) << r.out;
  RawBvh got;
  ASSERT_TRUE(ReadBvhFile(out, BvhReadOptions{}, &got).ok());
  ASSERT_EQ(got.num_frames, bvh.num_frames);
  EXPECT_NEAR(got.frame_time_s, bvh.frame_time_s, 1e-6);
  const Skeleton a = BvhSkeleton(bvh), b = BvhSkeleton(got);
  std::vector<Transform> la, lb, wa, wb;
  double worst = 0;
  for (std::int64_t f = 0; f < bvh.num_frames; ++f) {
    BvhFrameLocal(bvh, f, &la);
    BvhFrameLocal(got, f, &lb);
    LocalToWorld(a, la, &wa);
    LocalToWorld(b, lb, &wb);
    for (int j = 0; j < a.size(); ++j) worst = std::max(worst, (wa[j].translation - wb[j].translation).norm());
  }
  EXPECT_LT(worst, 1e-3);  // 6 decimals in the written file; the figure is ~100 units tall
}

TEST(ApplyCli, GltfTargetGetsTheAnimation) {
  TempDir dir;
  testing::WriteFile(dir.File("m.cfg"),
                     "# biovision to girl\n0;1;(0,0,0);(0,0,0);(0,0,0);(0,0,0);\n5;7;(0,0,0);(0,0,0);(0,0,0);(0,0,0);\n");
  const std::string out = dir.File("girl_walk.glb");
  const testing::CliResult r = RunCli({"apply", SharedDataset("bvh/biovision_classic/example1.bvh"),
                                       SharedDataset("gltf/raylib_cc0/girl.glb"), "--cfg", dir.File("m.cfg"), "-o", out,
                                       "--rest", "node", "--scale", "0.01", "--classic"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("node rest"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("classic"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("scale = 0.01"), std::string::npos) << r.out;
  Rig rig;
  ASSERT_TRUE(LoadRig(out, RigLoadOptions{}, &rig).ok());  // still a loadable rig
  EXPECT_EQ(rig.skeleton.size(), 24);
}

TEST(ApplyCli, TorqueLookupAndRecordedProvenance) {
  TempDir dir;
  const std::string motion = dir.File("walk.bvh");
  testing::WriteFile(motion, testing::ReadFile(SharedDataset("bvh/biovision_classic/example1.bvh")));
  CfgProvenance p;
  p.source = "walk.bvh";
  p.target = "walk.bvh";
  p.target_from_source_axes = TorqueZUpFromYUp();
  p.scale = 0.5;
  testing::WriteFile(dir.File("default.cfg"), MakeCfgComment(p) + "\n0;0;(0,0,0);(0,0,0);(0,0,0);(0,0,0);\n");
  const testing::CliResult r = RunCli({"apply", motion, motion, "-o", dir.File("out.bvh")});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("default.cfg"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("C from the cfg's comment line"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("scale = 0.5 "), std::string::npos) << r.out;
  // Explicit options win over the record.
  const testing::CliResult r2 =
      RunCli({"apply", motion, motion, "-o", dir.File("out2.bvh"), "--target-up", "y", "--scale", "2"});
  ASSERT_EQ(r2.exit_code, 0) << r2.err;
  EXPECT_NE(r2.out.find("--target-up y"), std::string::npos) << r2.out;
  EXPECT_NE(r2.out.find("scale = 2 "), std::string::npos) << r2.out;
}

TEST(ApplyCli, BadInputExitsTwoAndWritesNothing) {
  TempDir dir;
  const std::string source = SharedDataset("bvh/biovision_classic/example1.bvh");
  const std::string girl = SharedDataset("gltf/raylib_cc0/girl.glb");
  testing::WriteFile(dir.File("ok.cfg"), "#\n0;1;(0,0,0);(0,0,0);(0,0,0);(0,0,0);\n");
  testing::WriteFile(dir.File("bad_target.cfg"), "#\n0;1;(0,0,0);(0,0,0);(0,0,0);(0,0,0);\n1;99;(0,0,0);(0,0,0);(0,0,0);(0,0,0);\n");
  testing::WriteFile(dir.File("bad_source.cfg"), "#\n50;1;(0,0,0);(0,0,0);(0,0,0);(0,0,0);\n");
  testing::WriteFile(dir.File("dup.cfg"), "#\n0;1;(0,0,0);(0,0,0);(0,0,0);(0,0,0);\n1;1;(0,0,0);(0,0,0);(0,0,0);(0,0,0);\n");
  testing::WriteFile(dir.File("syntax.cfg"), "#\n0;1;(0,0,0);(0,0,0)(0,0,0);(0,0,0);\n");
  struct Case {
    std::vector<std::string> args;
    std::string message;  // a part of stderr
  };
  const std::string out = dir.File("out.glb");
  const Case cases[] = {
      {{"apply", source, girl, "--cfg", dir.File("bad_target.cfg"), "-o", out}, "bad_target.cfg:3: target node index 99"},
      {{"apply", source, girl, "--cfg", dir.File("bad_source.cfg"), "-o", out}, "bad_source.cfg:2:1: source bone index 50"},
      {{"apply", source, girl, "--cfg", dir.File("dup.cfg"), "-o", out}, "dup.cfg:3: target node 1"},
      {{"apply", source, girl, "--cfg", dir.File("syntax.cfg"), "-o", out}, "syntax.cfg:2:20: expected ';'"},
      {{"apply", source, girl, "--cfg", dir.File("missing.cfg"), "-o", out}, "missing.cfg"},
      {{"apply", source, dir.File("nope.glb"), "--cfg", dir.File("ok.cfg"), "-o", out}, "nope.glb"},
      {{"apply", source, girl, "--cfg", dir.File("ok.cfg"), "-o", out, "--skin", "4"}, "--skin 4 does not exist"},
      {{"apply", source, girl, "--cfg", dir.File("ok.cfg"), "-o", out, "--scale", "-1"}, "--scale -1"},
      {{"apply", source, girl, "--cfg", dir.File("ok.cfg"), "-o", out, "--target-up", "x"}, "--target-up"},
      {{"apply", source, source, "--cfg", dir.File("ok.cfg"), "-o", out}, "write .bvh instead"},
      {{"apply", source, girl, "--cfg", dir.File("ok.cfg"), "-o", dir.File("out.xyz")}, "unknown output format '.xyz'"},
      // .fbx/.dae output writes into a copy of an Assimp rig's scene; a glTF rig has none.
      {{"apply", source, girl, "--cfg", dir.File("ok.cfg"), "-o", dir.File("out.fbx")}, "needs a target read through Assimp"},
      {{"apply", source, girl, "--cfg", dir.File("ok.cfg"), "-o", source}, "output would overwrite the input"},
      {{"apply", source, girl, "-o", out}, "no --cfg given"},
  };
  for (const Case& c : cases) {
    const testing::CliResult r = RunCli(c.args);
    EXPECT_EQ(r.exit_code, 2) << c.message << "\n" << r.err;
    EXPECT_NE(r.err.find(c.message), std::string::npos) << r.err;
    EXPECT_FALSE(testing::FileExists(out)) << c.message;
    EXPECT_FALSE(testing::FileExists(dir.File("out.fbx")));
  }
}

}  // namespace
}  // namespace bvhfit
