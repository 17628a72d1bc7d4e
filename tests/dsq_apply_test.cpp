// `bvhfit apply ... -o walk.dsq` on real CMU motion: the DSQ read back (tests/dsq_reader.h)
// must hold the BVH's own rotations. With the BVH as its own target, C = I, scale 1 and an
// identity cfg (every P = F = I, every rest rotation D = I), Torque's formula
// local = D * P * F * R * F^-1 is R = Rbvh(frame) for every joint, and the root translation
// is the root's position channels: expected values that do not go through ApplyCfg.
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "src/bvh.h"
#include "tests/dsq_reader.h"
#include "tests/test_util.h"

namespace bvhfit {
namespace {

using bvhfit::testing::DsqFile;
using bvhfit::testing::FileExists;
using bvhfit::testing::ReadDsq;
using bvhfit::testing::ReadFile;
using bvhfit::testing::RunCli;
using bvhfit::testing::SharedDataset;
using bvhfit::testing::TempDir;
using bvhfit::testing::TorqueQuatToMatrix;
using bvhfit::testing::WriteFile;

std::string IdentityCfg(int joints) {
  std::string cfg = "# identity: every BVH joint drives the node with its own index\n";
  for (int j = 0; j < joints; ++j) {
    cfg += std::to_string(j) + ";" + std::to_string(j) + ";(0,0,0);(0,0,0);(0,0,0);(0,0,0);\n";
  }
  return cfg;
}

// The identity cfg for `bvh`'s joints, written into `dir`: its path.
std::string WriteIdentityCfg(const RawBvh& bvh, const TempDir& dir) {
  const std::string path = dir.File("identity.cfg");
  WriteFile(path, IdentityCfg(bvh.num_joints()));
  return path;
}

// `bvhfit apply` of `source` onto itself (Y up, scale 1) with `cfg`, then `extra`, into `out`.
testing::CliResult ApplyOntoItself(const std::string& source, const std::string& cfg, const std::string& out,
                                   const std::vector<std::string>& extra = {}) {
  std::vector<std::string> args = {"apply", source, source, "--cfg", cfg, "--target-up", "y", "--scale", "1"};
  args.insert(args.end(), extra.begin(), extra.end());
  args.insert(args.end(), {"-o", out});
  return RunCli(args);
}

void ExpectDsqHoldsTheBvh(const std::string& dsq_path, const RawBvh& bvh, unsigned flags, const std::string& name) {
  DsqFile d;
  ASSERT_TRUE(ReadDsq(ReadFile(dsq_path), &d)) << dsq_path;
  EXPECT_EQ(d.version, 24);
  EXPECT_EQ(d.sequence_name, name);
  EXPECT_EQ(d.flags, flags);
  ASSERT_EQ(static_cast<int>(d.node_names.size()), bvh.num_joints());
  for (int j = 0; j < bvh.num_joints(); ++j) EXPECT_EQ(d.node_names[j], bvh.joints[j].name);
  ASSERT_EQ(d.num_keyframes, bvh.num_frames);
  ASSERT_EQ(d.rotation_matters.Count(), bvh.num_joints());
  ASSERT_EQ(d.rotations.size(), static_cast<std::size_t>(bvh.num_joints() * bvh.num_frames));
  ASSERT_TRUE(d.translation_matters.Test(0));
  const double frames = static_cast<double>(bvh.num_frames);
  EXPECT_NEAR(d.duration, ((flags & 16u) ? frames : frames - 1) * bvh.frame_time_s, 1e-4);

  double worst = 0.0;
  for (int j = 0; j < bvh.num_joints(); ++j) {
    for (std::int64_t f = 0; f < bvh.num_frames; ++f) {
      const Mat3 expected = BvhJointRotation(bvh.joints[j], bvh.Row(f)).toRotationMatrix();
      const Mat3 got = TorqueQuatToMatrix(d.rotations[j * bvh.num_frames + f]);
      worst = std::max(worst, (got - expected).cwiseAbs().maxCoeff());
    }
  }
  // Quat16 steps are 1/32767 per component: matrices agree to ~1e-4.
  EXPECT_LT(worst, 1.2e-4);
  // Root translation = its position channels (Xposition Yposition Zposition come first).
  const BvhJoint& root = bvh.joints[0];
  ASSERT_GE(root.channels.size(), 3u);
  ASSERT_EQ(root.channels[0], BvhChannel::kXposition);
  for (std::int64_t f = 0; f < bvh.num_frames; ++f) {
    for (int k = 0; k < 3; ++k) {
      const double v = bvh.Row(f)[root.first_column + k];
      EXPECT_NEAR(d.translations[f][k], v, 1e-5 * (1.0 + std::abs(v))) << "frame " << f;
    }
  }
}

TEST(DsqApply, CmuMotionOntoItsOwnSkeleton) {
  const std::string source = SharedDataset("bvh/makehuman_cmu/12_03_cmu_mb.bvh");
  if (!FileExists(source)) GTEST_SKIP() << "no shared datasets";
  RawBvh bvh;
  ASSERT_TRUE(ReadBvhFile(source, BvhReadOptions{}, &bvh).ok());
  TempDir dir;
  const std::string cfg = WriteIdentityCfg(bvh, dir);

  const std::string once = dir.File("walk.dsq");
  const auto r1 = ApplyOntoItself(source, cfg, once);
  ASSERT_EQ(r1.exit_code, 0) << r1.err;
  ExpectDsqHoldsTheBvh(once, bvh, 0u, "12_03_cmu_mb");

  const std::string loop = dir.File("loop.DSQ");  // the extension in any case
  const auto r2 = ApplyOntoItself(source, cfg, loop, {"--cyclic"});
  ASSERT_EQ(r2.exit_code, 0) << r2.err;
  ExpectDsqHoldsTheBvh(loop, bvh, 16u, "12_03_cmu_mb");
}

TEST(DsqApply, BlendFlagAndFirstFrameIdentity) {
  const std::string source = SharedDataset("bvh/makehuman_cmu/12_03_cmu_mb.bvh");
  if (!FileExists(source)) GTEST_SKIP() << "no shared datasets";
  RawBvh bvh;
  ASSERT_TRUE(ReadBvhFile(source, BvhReadOptions{}, &bvh).ok());
  TempDir dir;
  const std::string out = dir.File("blend.dsq");
  const auto r = ApplyOntoItself(source, WriteIdentityCfg(bvh, dir), out, {"--blend"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  DsqFile d;
  ASSERT_TRUE(ReadDsq(ReadFile(out), &d));
  EXPECT_EQ(d.flags, 8u);
  // Keyframe f of joint j is R_j(0)^-1 * R_j(f).
  const std::int64_t n = bvh.num_frames;
  for (int j = 0; j < bvh.num_joints(); ++j) {
    const Mat3 r0 = BvhJointRotation(bvh.joints[j], bvh.Row(0)).toRotationMatrix();
    for (std::int64_t f : {std::int64_t{0}, n / 2, n - 1}) {
      const Mat3 expected = r0.transpose() * BvhJointRotation(bvh.joints[j], bvh.Row(f)).toRotationMatrix();
      EXPECT_LT((TorqueQuatToMatrix(d.rotations[j * n + f]) - expected).cwiseAbs().maxCoeff(), 1.2e-4);
    }
  }
}

TEST(DsqApply, FailedRunWritesNoFile) {
  const std::string source = SharedDataset("bvh/makehuman_cmu/12_03_cmu_mb.bvh");
  if (!FileExists(source)) GTEST_SKIP() << "no shared datasets";
  TempDir dir;
  WriteFile(dir.File("bad.cfg"), "# bad\n0;0;(0,0,0);(0,0,0);(zero,0,0);(0,0,0);\n");
  const std::string out = dir.File("walk.dsq");
  const auto r = RunCli({"apply", source, source, "--cfg", dir.File("bad.cfg"), "-o", out});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_FALSE(FileExists(out));
}

}  // namespace
}  // namespace bvhfit
