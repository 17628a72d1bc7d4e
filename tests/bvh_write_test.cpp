// BVH writer, clean and crop as properties over every real file (plus the shipped walk):
// parse -> write -> parse keeps joints and values within the printed precision, clean keeps
// every joint's world position on every frame within a bound derived from --decimals, and
// crop keeps exactly the chosen rows.
#include <charconv>
#include <cmath>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "src/bvh.h"
#include "src/bvh_clean.h"
#include "tests/test_util.h"

namespace bvhfit {
namespace {

using testing::AllSharedBvhFiles;
using testing::SharedDataset;

std::vector<std::string> AllFiles() {
  std::vector<std::string> files = AllSharedBvhFiles();
  const std::string walk = testing::SourcePath("datasets/walk_cmu31.bvh");
  if (testing::FileExists(walk)) files.push_back(walk);
  return files;
}

void ExpectSameHierarchy(const RawBvh& a, const RawBvh& b, double offset_tolerance, const std::string& what) {
  ASSERT_EQ(a.num_joints(), b.num_joints()) << what;
  for (int i = 0; i < a.num_joints(); ++i) {
    EXPECT_EQ(a.joints[i].name, b.joints[i].name) << what;
    EXPECT_EQ(a.joints[i].parent, b.joints[i].parent) << what;
    EXPECT_EQ(a.joints[i].channels, b.joints[i].channels) << what << " " << a.joints[i].name;
    EXPECT_LE((a.joints[i].offset - b.joints[i].offset).cwiseAbs().maxCoeff(), offset_tolerance) << what;
    ASSERT_EQ(a.joints[i].end_sites.size(), b.joints[i].end_sites.size()) << what;
    for (size_t k = 0; k < a.joints[i].end_sites.size(); ++k) {
      EXPECT_LE((a.joints[i].end_sites[k] - b.joints[i].end_sites[k]).cwiseAbs().maxCoeff(), offset_tolerance);
    }
  }
}

// Values compared joint by joint (columns follow joint order after writing).
double MaxValueDifference(const RawBvh& a, const RawBvh& b) {
  double worst = 0.0;
  for (std::int64_t f = 0; f < a.num_frames; ++f) {
    for (int j = 0; j < a.num_joints(); ++j) {
      for (size_t k = 0; k < a.joints[j].channels.size(); ++k) {
        const double va = a.Row(f)[a.joints[j].first_column + static_cast<int>(k)];
        const double vb = b.Row(f)[b.joints[j].first_column + static_cast<int>(k)];
        worst = std::max(worst, std::abs(va - vb));
      }
    }
  }
  return worst;
}

TEST(BvhWrite, RoundTripEveryRealFileWithinPrintedPrecision) {
  for (const std::string& path : AllFiles()) {
    RawBvh original;
    ASSERT_TRUE(ReadBvhFile(path, {}, &original)) << path;
    for (int decimals : {6, 3}) {
      BvhWriteOptions options;
      options.decimals = decimals;
      const std::string text = WriteBvhToString(original, options);
      RawBvh again;
      BvhReadOptions read;
      read.position_mode = original.position_mode;
      const Status s = ParseBvh(text, "rewritten.bvh", read, &again);
      ASSERT_TRUE(s) << path << ": " << s.message();
      EXPECT_TRUE(again.warnings.empty()) << path;
      const double half_unit = 0.5 * std::pow(10.0, -decimals) * (1 + 1e-9);
      ExpectSameHierarchy(original, again, half_unit, path);
      ASSERT_EQ(again.num_frames, original.num_frames) << path;
      EXPECT_EQ(again.frame_time_s, original.frame_time_s) << path;
      EXPECT_LE(MaxValueDifference(original, again), half_unit) << path << " decimals " << decimals;
    }
  }
}

TEST(BvhWrite, ShortestFormIsExact) {
  for (const std::string& path : AllFiles()) {
    RawBvh original;
    ASSERT_TRUE(ReadBvhFile(path, {}, &original)) << path;
    BvhWriteOptions options;
    options.decimals = -1;
    RawBvh again;
    ASSERT_TRUE(ParseBvh(WriteBvhToString(original, options), "exact.bvh", {}, &again)) << path;
    ExpectSameHierarchy(original, again, 0.0, path);
    EXPECT_EQ(MaxValueDifference(original, again), 0.0) << path;
    EXPECT_EQ(again.position_mode, original.position_mode) << path;
  }
}

TEST(BvhWrite, NumberFormatting) {
  RawBvh bvh;
  ASSERT_TRUE(ParseBvh("HIERARCHY\nROOT a\n{\nOFFSET 1.25 -0.0000001 0\nCHANNELS 3 Xrotation Yrotation Zrotation\n}\n"
                       "MOTION\nFrames: 1\nFrame Time: .0083333\n12.5004 -0.0004 1e-20\n",
                       "f.bvh", {}, &bvh));
  BvhWriteOptions options;
  options.decimals = 3;
  const std::string text = WriteBvhToString(bvh, options);
  EXPECT_NE(text.find("OFFSET 1.25 0 0\n"), std::string::npos) << text;  // "-0.000" is written "0"
  EXPECT_NE(text.find("Frame Time: 0.0083333\n"), std::string::npos) << text;
  EXPECT_NE(text.find("\n12.5 0 0\n"), std::string::npos) << text;
}

// A bound on how far rounding can move joint j: each ancestor a's rotation angles move by at
// most r (3 channels, so the rotation by at most 3r radians), which moves j by at most
// 3r * |j - a| <= 3r * L_j, L_j = sum of the chain's local translation lengths; each local
// translation moves by at most sqrt(3) r. Summed over the chain (depth_j joints). Position
// channels that varied and were dropped add their reported per-axis loss (times sqrt(3)).
// Bandai's Hips (under a dummy root) carries the root motion in non-root position channels:
// default clean drops and reports it; --keep-positions must then be lossless too.
void CheckCleanPreservesWorldPositions(const std::string& path, const BvhCleanOptions& options,
                                       int* varying_joints) {
  RawBvh original;
  ASSERT_TRUE(ReadBvhFile(path, {}, &original)) << path;
  RawBvh cleaned;
  BvhCleanReport report;
  ASSERT_TRUE(CleanBvh(original, options, &cleaned, &report)) << path;
  *varying_joints = report.dropped_varying_position_joints;
  {
    BvhWriteOptions write;
    write.decimals = options.decimals;
    RawBvh reread;
    const Status s = ParseBvh(WriteBvhToString(cleaned, write), "cleaned.bvh", {}, &reread);
    ASSERT_TRUE(s) << path << ": " << s.message();
    ASSERT_EQ(reread.num_frames, original.num_frames) << path;
    for (int j = 0; j < reread.num_joints() && !options.keep_positions; ++j) {
      if (reread.joints[j].parent == kNoParent) continue;
      for (BvhChannel c : reread.joints[j].channels) {
        EXPECT_FALSE(c <= BvhChannel::kZposition) << path << ": non-root joint kept a position channel";
      }
    }
    if (options.keep_positions) {
      EXPECT_EQ(reread.position_mode, original.position_mode) << path;
    }
    const double r = 0.5 * std::pow(10.0, -options.decimals) + options.epsilon;
    const double angle_error = DegToRad(3 * r);
    std::vector<Transform> local, world_a, world_b;
    double worst_ratio = 0.0;
    for (std::int64_t f = 0; f < original.num_frames; ++f) {
      BvhFrameLocal(original, f, &local);
      BvhFrameWorld(original, f, &world_a);
      BvhFrameWorld(reread, f, &world_b);
      std::vector<double> chain_length(local.size()), depth(local.size()), dropped(local.size());
      for (int j = 0; j < original.num_joints(); ++j) {
        const int p = original.joints[j].parent;
        chain_length[j] = p == kNoParent ? 0.0 : chain_length[p] + local[j].translation.norm();
        depth[j] = (p == kNoParent ? 0.0 : depth[p]) + 1.0;
        dropped[j] = (p == kNoParent ? 0.0 : dropped[p]) + std::sqrt(3.0) * report.position_error[j];
        const double bound = depth[j] * (angle_error * chain_length[j] + std::sqrt(3.0) * r) + dropped[j] + 1e-9;
        const double error = (world_a[j].translation - world_b[j].translation).norm();
        worst_ratio = std::max(worst_ratio, error / bound);
        if (error > bound) {
          ADD_FAILURE() << path << " frame " << f << " joint " << original.joints[j].name << ": moved " << error
                        << " > bound " << bound;
          return;
        }
      }
    }
    // The bound must not be vacuous: rounding to 3 decimals really moves something somewhere
    // (checked loosely: the worst joint uses a visible part of its bound on multi-frame clips).
    if (original.num_frames > 10) {
      EXPECT_GT(worst_ratio, 1e-4) << path;
    }
  }
}

// What the writer wrote before its integer fast path: std::to_chars, trimmed, "-0" as "0".
std::string ToCharsReference(double v, int decimals) {
  char tmp[kBvhNumberChars];
  char* stop = decimals < 0 ? std::to_chars(tmp, tmp + sizeof tmp, v).ptr
                            : std::to_chars(tmp, tmp + sizeof tmp, v, std::chars_format::fixed, decimals).ptr;
  if (decimals > 0) {
    while (stop[-1] == '0') --stop;
    if (stop[-1] == '.') --stop;
  }
  std::string text(tmp, stop);
  return text == "-0" ? "0" : text;
}

TEST(BvhWrite, FormatBvhNumberIsToCharsFixedTrimmed) {
  std::vector<double> values = {0.0, -0.0, 1.0, -1.0, 0.5, 2.5, 1.25, 0.125, 122.0703125, -122.0703125,
                                1e-7, -1e-7, 4e-7, -4e-7, 5e-7, -5e-7, 6e-7, 9.9999995, 0.0000005, 1234567.891,
                                4.5e9, 4.6e9, 1e10, -1e15, 1e300, 5e-324, 179.99999999, -89.9999995, 0.1, 0.7};
  std::mt19937_64 random(16);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  std::uniform_int_distribution<int> exponent(-12, 12);
  for (int i = 0; i < 200000; ++i) values.push_back(unit(random) * std::pow(10.0, exponent(random)));
  // Exact ties and their neighbours at 6 decimals: k + 0.5 millionths held exactly in binary
  // (multiples of 2^-7 whose millionths end in 5), one ulp either side.
  for (int k = 1; k < 2000; k += 2) {
    const double tie = k / 128.0;
    values.push_back(tie);
    values.push_back(std::nextafter(tie, 0.0));
    values.push_back(std::nextafter(tie, 1e9));
    values.push_back(-tie);
  }
  // Ties at larger magnitudes, where p's own rounding error (up to |p| * 2^-53) is widest:
  // whole + k / 2^s, exact in binary, with one and two ulps either side.
  for (double whole : {1.0, 999.0, 65535.0, 4.0e6, 3.0e8}) {
    for (int k = 1; k < 64; k += 2) {
      const double tie = whole + k / 128.0;
      double below = tie, above = tie;
      values.push_back(tie);
      values.push_back(-tie);
      for (int step = 0; step < 2; ++step) {
        below = std::nextafter(below, 0.0);
        above = std::nextafter(above, 1e300);
        values.push_back(below);
        values.push_back(above);
      }
    }
  }
  int checked = 0;
  for (double v : values) {
    for (int decimals : {-1, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 12}) {
      char out[kBvhNumberChars];
      const std::string text(out, FormatBvhNumber(v, decimals, out));
      ASSERT_EQ(text, ToCharsReference(v, decimals)) << "value " << v << " decimals " << decimals;
      ++checked;
    }
  }
  EXPECT_GT(checked, 2000000);
}

TEST(BvhClean, WorldPositionsPreservedOnEveryFrameOfEveryRealFile) {
  int files_with_loss = 0;
  for (const std::string& path : AllFiles()) {
    int varying = 0;
    CheckCleanPreservesWorldPositions(path, BvhCleanOptions(), &varying);  // decimals 3, epsilon 1e-6
    if (varying == 0) continue;
    ++files_with_loss;
    EXPECT_NE(path.find("bandai_namco"), std::string::npos) << path << ": unexpected varying non-root positions";
    BvhCleanOptions keep;
    keep.keep_positions = true;
    CheckCleanPreservesWorldPositions(path, keep, &varying);
    EXPECT_EQ(varying, 0) << path;
  }
  EXPECT_EQ(files_with_loss, 5);  // the five Bandai clips, and only those
}

TEST(BvhClean, FoldsConstantPositionsDropsUnitScalesAndReportsVaryingPositions) {
  const char* text =
      "HIERARCHY\nROOT r\n{\nOFFSET 0 0 0\nCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n"
      "JOINT a\n{\nOFFSET 0 10 0\nCHANNELS 9 Xposition Yposition Zposition Zrotation Xrotation Yrotation Xscale Yscale Zscale\n"
      "JOINT b\n{\nOFFSET 0 5 0\nCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n"
      "End Site\n{\nOFFSET 0 1 0\n}\n}\n}\n}\n"
      "MOTION\nFrames: 2\nFrame Time: 0.1\n"
      // r: pos, rot | a: pos (constant 1,2,3), rot, scale 1 | b: pos varies in x by 4
      "0 0 0 0 0 0   1 2 3 10 0 0 1 1 1   0 0 0 0 0 0.0000001\n"
      "5 0 0 0 0 0   1 2 3 20 0 0 1 1 1   4 0 0 0 0 0\n";
  RawBvh bvh;
  BvhReadOptions read;
  read.position_mode = PositionMode::kAdd;
  ASSERT_TRUE(ParseBvh(text, "c.bvh", read, &bvh));
  RawBvh cleaned;
  BvhCleanReport report;
  ASSERT_TRUE(CleanBvh(bvh, BvhCleanOptions(), &cleaned, &report));
  EXPECT_EQ(cleaned.joints[0].channels.size(), 6u);  // root keeps its positions
  EXPECT_EQ(cleaned.joints[1].channels.size(), 3u);
  EXPECT_EQ(cleaned.joints[2].channels.size(), 3u);
  EXPECT_EQ(cleaned.joints[1].offset, Vec3(1, 12, 3));  // add mode: OFFSET + constant channel
  EXPECT_EQ(cleaned.joints[2].offset, Vec3(2, 5, 0));   // mean of x = 0 and x = 4
  EXPECT_EQ(report.folded_position_joints, 1);
  EXPECT_EQ(report.dropped_varying_position_joints, 1);
  EXPECT_DOUBLE_EQ(report.max_dropped_position_error, 2.0);
  EXPECT_EQ(report.dropped_scale_channels, 3);
  EXPECT_EQ(report.values_zeroed, 1);
  EXPECT_EQ(cleaned.num_columns, 12);
  EXPECT_EQ(cleaned.Row(1)[6], 20.0);  // a's Zrotation, now right after the root's 6
  // keep_positions keeps them.
  BvhCleanOptions keep;
  keep.keep_positions = true;
  ASSERT_TRUE(CleanBvh(bvh, keep, &cleaned, &report));
  EXPECT_EQ(cleaned.joints[2].channels.size(), 6u);
  EXPECT_EQ(cleaned.joints[1].channels.size(), 6u);
}

TEST(BvhCrop, KeepsExactlyTheChosenFrames) {
  RawBvh bvh;
  ASSERT_TRUE(ReadBvhFile(SharedDataset("bvh/assimp_cmu/01_01.bvh"), {}, &bvh));
  std::int64_t first = 0, last = 0;
  ASSERT_TRUE(ParseFrameRange("10:20", bvh.num_frames, &first, &last));
  RawBvh cropped;
  ASSERT_TRUE(CropBvh(bvh, first, last, &cropped));
  ASSERT_EQ(cropped.num_frames, 11);
  for (int f = 0; f < 11; ++f) {
    for (int c = 0; c < bvh.num_columns; ++c) ASSERT_EQ(cropped.Row(f)[c], bvh.Row(10 + f)[c]);
  }
  ASSERT_TRUE(ParseFrameRange("2740:", bvh.num_frames, &first, &last));
  EXPECT_EQ(last, 2751);
  ASSERT_TRUE(ParseFrameRange(":5", bvh.num_frames, &first, &last));
  EXPECT_EQ(first, 0);
  EXPECT_FALSE(ParseFrameRange("5:2", bvh.num_frames, &first, &last));
  EXPECT_FALSE(ParseFrameRange("0:2752", bvh.num_frames, &first, &last));
  EXPECT_FALSE(ParseFrameRange("x:2", bvh.num_frames, &first, &last));
  EXPECT_FALSE(ParseFrameRange("3", bvh.num_frames, &first, &last));
}

}  // namespace
}  // namespace bvhfit
