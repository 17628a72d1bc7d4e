// The summary read `info` uses (BvhReadOptions::max_stored_frames: chunked, a sample of
// frames kept) must see exactly what a whole read sees: the same hierarchy, frame count,
// warnings and position mode, the same rows where it keeps them, and the same error, at
// the same line and column, for every fault, including faults at a chunk boundary.
#include <cstdio>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "src/bvh.h"
#include "tests/test_util.h"

namespace bvhfit {
namespace {

using testing::AllSharedBvhFiles;
using testing::TempDir;

BvhReadOptions Summary(std::int64_t max_stored) {
  BvhReadOptions options;
  options.max_stored_frames = max_stored;
  return options;
}

void ExpectSameRead(const std::string& path, std::int64_t max_stored) {
  SCOPED_TRACE(path + " max_stored_frames=" + std::to_string(max_stored));
  RawBvh whole, summary;
  const Status a = ReadBvhFile(path, BvhReadOptions(), &whole);
  const Status b = ReadBvhFile(path, Summary(max_stored), &summary);
  ASSERT_EQ(a.ok(), b.ok()) << a.message() << " | " << b.message();
  if (!a.ok()) {
    EXPECT_EQ(a.message(), b.message());
    return;
  }
  ASSERT_EQ(whole.num_joints(), summary.num_joints());
  for (int j = 0; j < whole.num_joints(); ++j) {
    EXPECT_EQ(whole.joints[j].name, summary.joints[j].name);
    EXPECT_EQ(whole.joints[j].offset, summary.joints[j].offset);
    EXPECT_EQ(whole.joints[j].channels, summary.joints[j].channels);
  }
  EXPECT_EQ(whole.num_frames, summary.num_frames);
  EXPECT_EQ(whole.declared_frames, summary.declared_frames);
  EXPECT_EQ(whole.frame_time_s, summary.frame_time_s);
  EXPECT_EQ(whole.warnings, summary.warnings);
  EXPECT_EQ(whole.frame_stride, 1);
  ASSERT_GE(summary.frame_stride, 1);
  // Bounded: at most about twice the asked-for sample, and frame 0 always kept.
  EXPECT_LE(summary.num_stored_frames(), 2 * max_stored + 1);
  const std::int64_t expected_rows = whole.num_frames == 0 ? 0 : (whole.num_frames - 1) / summary.frame_stride + 1;
  ASSERT_EQ(summary.num_stored_frames(), expected_rows);
  for (std::int64_t k = 0; k < summary.num_stored_frames(); ++k) {
    const double* s = summary.Row(k);
    const double* w = whole.Row(k * summary.frame_stride);
    for (int c = 0; c < whole.num_columns; ++c) ASSERT_EQ(s[c], w[c]) << "stored row " << k << " column " << c;
  }
  // The mode is decided on a sample either way; on these files both samples agree.
  EXPECT_EQ(whole.position_mode, summary.position_mode);
  EXPECT_EQ(whole.position_mode_detected, summary.position_mode_detected);
}

TEST(BvhSummaryRead, EveryRealFileReadsTheSame) {
  const std::vector<std::string> files = AllSharedBvhFiles();
  ASSERT_GE(files.size(), 10u);
  for (const std::string& path : files) {
    ExpectSameRead(path, 1000);
    ExpectSameRead(path, 7);  // forces the sample to thin many times
  }
}

// Faults placed around the 1 MiB chunk boundary and elsewhere: a bad number, a missing
// value, an extra value, a cut file, CRLF line ends.
TEST(BvhSummaryRead, FaultsAnywhereGiveTheSameError) {
  const std::string original = testing::ReadFile(testing::SharedDataset("bvh/assimp_cmu/01_01.bvh"));
  ASSERT_GT(original.size(), 3u << 20 >> 1);
  TempDir dir;
  const std::string path = dir.File("fault.bvh");
  const size_t motion = original.find("MOTION");
  ASSERT_NE(motion, std::string::npos);
  std::vector<size_t> positions = {motion + 200, (1u << 20) - 2, (1u << 20) - 1, 1u << 20, (1u << 20) + 1,
                                   (1u << 20) + 3, original.size() - 3};
  int cases = 0;
  for (size_t at : positions) {
    // The nearest number start at or after `at`.
    size_t p = at;
    while (p < original.size() && !(original[p] >= '0' && original[p] <= '9')) ++p;
    ASSERT_LT(p, original.size());
    const std::vector<std::string> faults = {
        original.substr(0, p) + "x" + original.substr(p),            // a bad number
        original.substr(0, p) + "1e999 " + original.substr(p),       // not finite, one value too many
        original.substr(0, p),                                       // cut
        original.substr(0, p) + "\n" + original.substr(p),           // a line split in two
    };
    for (const std::string& text : faults) {
      testing::WriteFile(path, text);
      ExpectSameRead(path, 1000);
      ++cases;
    }
  }
  // CRLF with a CR as the last byte of the first chunk.
  std::string crlf;
  for (char c : original) {
    if (c == '\n' && (crlf.empty() || crlf.back() != '\r')) crlf += '\r';
    crlf += c;
  }
  testing::WriteFile(path, crlf);
  ExpectSameRead(path, 1000);
  EXPECT_EQ(cases, 28);
}

TEST(BvhSummaryRead, HeaderFaultsAndShortFilesGiveTheSameError) {
  TempDir dir;
  const std::string path = dir.File("h.bvh");
  const std::vector<std::string> texts = {
      "",
      "HIERARCHY\nROOT a\n{\n OFFSET 0 0 0\n CHANNELS 3 Xposition Yposition Zposition\n}\nMOTION\nFrames: 2\n"
      "Frame Time: 0.0333",  // frame time is the last token of the file
      "HIERARCHY\nROOT a\n{\n OFFSET 0 0 0\n CHANNELS 1 Xposition\n}\nMOTION\nFrames: 1\nFrame Time: 0.1 junk\n1\n",
      "HIERARCHY\nROOT a\n{\n OFFSET 0 0 0\n CHANNELS 1 Xposition\n}\nMOTION\nFrames: 1\nFrame Time: 0.1\n1",
      "HIERARCHY\nROOT a\n{\n OFFSET 0 0 zero\n}\nMOTION\n",
      "HIERARCHY\nROOT a\n{\n OFFSET 0 0 0\n CHANNELS 1 Xposition\n}\nMOTION\nFrames: 9\nFrame Time: 0.1\n1\n2\n",
  };
  for (const std::string& text : texts) {
    testing::WriteFile(path, text);
    ExpectSameRead(path, 1000);
  }
  // A header longer than the first 64 KiB prefix: many joints.
  std::string big = "HIERARCHY\nROOT r\n{\n OFFSET 0 0 0\n CHANNELS 3 Xrotation Yrotation Zrotation\n";
  for (int i = 0; i < 3000; ++i) big += " JOINT j" + std::to_string(i) + "\n {\n  OFFSET 0 1 0\n  End Site\n  {\n   OFFSET 0 1 0\n  }\n }\n";
  big += "}\nMOTION\nFrames: 2\nFrame Time: 0.5\n1 2 3\n4 5 6\n";
  ASSERT_GT(big.size(), 64u << 10);
  testing::WriteFile(path, big);
  ExpectSameRead(path, 1000);
}

}  // namespace
}  // namespace bvhfit
