// The bad-BVH corpus, generated here from a real file rather than picked by hand: the
// Biovision example (18 joints, 2 frames) cut at every section boundary of its text,
// with frame rows one value short and one long, NaN/inf, absurd declared counts, and
// synthetic monsters (100,000-level hierarchy, 50,000 joints, binary data). Every case
// goes through `bvhfit info` and `bvhfit clean` and must meet the contract in
// tests/badinput_util.h (exit 2, a message naming the file and line, no output).
//
// Decisions where the issue leaves room (documented here, asserted below):
//   - A file cut exactly at the end of a frame row cannot be told from a miscounted
//     "Frames:" (assimp's Boxing_Toes declares one frame fewer than it has), so, as the
//     foundation issue says, it loads the complete rows with a warning naming the declared
//     count. A declared count the remaining bytes cannot hold (10^9) is an error.
//   - Duplicate joint names: the file still loads (cfg lines address bones by index, so
//     `info`, `clean` and `apply` work), with a warning naming the name and both lines;
//     name-based mapping is what must not silently pick one of them.
//   - Joint names that are not valid UTF-8: an error naming the line, because every
//     format we write (JSON, glTF, cfg comments) needs UTF-8 and a silently repaired name
//     would no longer match a user's --map file.
//   - 100,000 levels and 50,000 joints: errors (limits far above any real rig; the
//     largest here has 173 joints), so no later stage sees quadratic work.
#include <algorithm>
#include <cstdint>
#include <random>
#include <regex>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "tests/badinput_util.h"
#include "tests/test_util.h"

namespace bvhfit::testing {
namespace {

struct BadBvh {
  std::string name;      // file name, also the test's trace
  std::string contents;
  int line_lo = 0;       // the message names a line in [line_lo, line_hi]; 0, 0: any
  int line_hi = 0;
};
BadBvh At(std::string name, std::string contents, int line) { return {std::move(name), std::move(contents), line, line}; }

int LineOf(const std::string& text, size_t pos) {
  return 1 + static_cast<int>(std::count(text.begin(), text.begin() + static_cast<std::ptrdiff_t>(pos), '\n'));
}

// 1-based line index of the first frame row (the line after "Frame Time:").
size_t FrameRowStart(const std::string& text, int row) {
  size_t pos = text.find("Frame Time:");
  pos = text.find('\n', pos) + 1;
  for (int r = 0; r < row; ++r) pos = text.find('\n', pos) + 1;
  return pos;
}

// The byte range [begin, end) of value `k` (0-based) in the row starting at `row_start`.
std::pair<size_t, size_t> ValueRange(const std::string& text, size_t row_start, int k) {
  size_t pos = row_start;
  auto is_space = [](char c) { return c == ' ' || c == '\t'; };
  for (int i = 0;; ++i) {
    while (is_space(text[pos])) ++pos;
    size_t end = pos;
    while (end < text.size() && !is_space(text[end]) && text[end] != '\n' && text[end] != '\r') ++end;
    if (i == k) return {pos, end};
    pos = end;
  }
}

int CountValues(const std::string& text, size_t row_start) {
  const size_t row_end = text.find('\n', row_start);
  int n = 0;
  bool in_value = false;
  for (size_t i = row_start; i < row_end; ++i) {
    const bool space = text[i] == ' ' || text[i] == '\t' || text[i] == '\r';
    if (!space && !in_value) ++n;
    in_value = !space;
  }
  return n;
}

std::vector<BadBvh> TruncationCases(const std::string& real) {
  std::vector<BadBvh> cases;
  const size_t motion = real.find("MOTION");
  std::vector<std::pair<size_t, std::string>> cuts;
  // Every occurrence of every section keyword in the hierarchy, cut just before and just
  // after it; the keywords after MOTION once each.
  const std::vector<std::string> keywords = {"HIERARCHY", "ROOT", "JOINT", "{", "OFFSET", "CHANNELS",
                                             "End Site", "}", "MOTION", "Frames:", "Frame Time:"};
  for (const std::string& k : keywords) {
    for (size_t pos = real.find(k); pos != std::string::npos && pos <= motion + 40; pos = real.find(k, pos + 1)) {
      cuts.emplace_back(pos, "before_" + k);
      cuts.emplace_back(pos + k.size(), "after_" + k);
    }
  }
  // Mid-frame: inside the first and the last row, at a value boundary and inside a number.
  for (int row : {0, 1}) {
    const size_t start = FrameRowStart(real, row);
    const int n = CountValues(real, start);
    const auto [b, e] = ValueRange(real, start, n / 2);
    cuts.emplace_back(b, "row" + std::to_string(row) + "_at_value_" + std::to_string(n / 2));
    cuts.emplace_back(b + (e - b) / 2 + 1, "row" + std::to_string(row) + "_inside_value_" + std::to_string(n / 2));
  }
  std::sort(cuts.begin(), cuts.end());
  cuts.erase(std::unique(cuts.begin(), cuts.end(),
                         [](const auto& a, const auto& b) { return a.first == b.first; }),
             cuts.end());
  int i = 0;
  for (const auto& [pos, label] : cuts) {
    if (pos == 0 || pos >= real.size()) continue;  // the empty file is its own case
    std::string text = real.substr(0, pos);
    std::string name = "trunc" + std::to_string(i++) + "_" + label + ".bvh";
    std::replace(name.begin(), name.end(), ' ', '_');
    std::replace(name.begin(), name.end(), '{', 'L');
    std::replace(name.begin(), name.end(), '}', 'R');
    std::replace(name.begin(), name.end(), ':', '_');
    // The fault is at the end of the text; a reader may name the end or the construct
    // left open (a ROOT line, the Frames: line), so any line up to the end.
    cases.push_back({name, text, 1, LineOf(text, text.size())});
  }
  return cases;
}

std::vector<BadBvh> FrameValueCases(const std::string& real) {
  std::vector<BadBvh> cases;
  for (int row : {0, 1}) {
    const size_t start = FrameRowStart(real, row);
    const int line = LineOf(real, start);
    const int n = CountValues(real, start);
    const std::string r = std::to_string(row);
    {  // one value short: drop the last value of the row
      const auto [b, e] = ValueRange(real, start, n - 1);
      std::string t = real;
      t.erase(b, e - b);
      cases.push_back(At("row" + r + "_one_short.bvh", t, line));
    }
    {  // one value long
      const auto [b, e] = ValueRange(real, start, n - 1);
      std::string t = real;
      t.insert(e, "\t0.00");
      cases.push_back(At("row" + r + "_one_long.bvh", t, line));
    }
    // Non-finite numbers in a rotation column and in the root position.
    const std::vector<std::string> bad_numbers = {"nan", "NaN", "-nan", "inf", "-inf", "Infinity", "1e999", "-1e400"};
    for (size_t k = 0; k < bad_numbers.size(); ++k) {
      const auto [b, e] = ValueRange(real, start, k % 2 == 0 ? 4 : 0);
      std::string t = real;
      t.replace(b, e - b, bad_numbers[k]);
      cases.push_back(At("row" + r + "_value_" + std::to_string(k) + "_" + bad_numbers[k] + ".bvh", t, line));
    }
  }
  // Non-finite numbers in the hierarchy and the frame time.
  {
    std::string t = real;
    const size_t offset = t.find("OFFSET", t.find("JOINT"));
    const size_t value = t.find_first_not_of(" \t", offset + 6);
    t.replace(value, t.find_first_of(" \t", value) - value, "nan");
    cases.push_back(At("offset_nan.bvh", t, LineOf(t, offset)));
  }
  // Finite but out of range (1e-6 .. 3600 s): 1e-320 made every glTF key time 0 and
  // "inf fps"; 1e300 made a 300-digit duration and null glTF min/max.
  for (const std::string ft : {"nan", "inf", "0", "-0.033333", "1e999", "1e-320", "1e300", "9.9e-7", "3600.5"}) {
    std::string t = real;
    const size_t pos = t.find("Frame Time:");
    const size_t value = t.find_first_not_of(" \t", pos + 11);
    t.replace(value, t.find_first_of("\r\n", value) - value, ft);
    cases.push_back(At("frame_time_" + ft + ".bvh", t, LineOf(t, pos)));
  }
  return cases;
}

// The text with the OFFSET values of the joint declared by `joint_line` (e.g. "JOINT
// Chest") replaced by `values`; *line is set to that OFFSET's line.
std::string WithOffset(const std::string& text, const std::string& joint_line, const std::string& values, int* line) {
  std::string t = text;
  const size_t offset = t.find("OFFSET", t.find(joint_line));
  t.replace(offset, t.find('\n', offset) - offset, "OFFSET " + values);
  *line = LineOf(t, offset);
  return t;
}

// Numbers each finite whose sums are not (or exceed the world extent bound, 1e150):
// OFFSETs down a chain, an End Site, root and non-root position values in a frame.
std::vector<BadBvh> NumericRangeCases(const std::string& real) {
  std::vector<BadBvh> cases;
  int line = 0;
  {  // 1e308 twice down one chain (the file): each finite, their sum is not;
     // the first is already beyond the bound
    std::string t = WithOffset(real, "JOINT Chest", "0 1e308 0", &line);
    const int first = line;
    t = WithOffset(t, "JOINT Neck", "0 1e308 0", &line);
    cases.push_back(At("offset_chain_overflow.bvh", t, first));
  }
  {  // each within the bound, their sum down the chain not: the second is named
    std::string t = WithOffset(real, "JOINT Chest", "0 8e149 0", &line);
    t = WithOffset(t, "JOINT Neck", "0 -8e149 0", &line);
    cases.push_back(At("offset_chain_sum.bvh", t, line));
  }
  {  // one OFFSET whose length overflows when squared
    const std::string t = WithOffset(real, "JOINT LeftHand", "1e200 1e200 1e200", &line);
    cases.push_back(At("offset_1e200.bvh", t, line));
  }
  {  // just above the bound
    const std::string t = WithOffset(real, "JOINT Head", "0 1.1e150 0", &line);
    cases.push_back(At("offset_above_bound.bvh", t, line));
  }
  {  // an End Site beyond a chain within the bound
    std::string t = WithOffset(real, "JOINT Head", "0 8e149 0", &line);
    const size_t site = t.find("OFFSET", t.find("End Site", t.find("JOINT Head")));
    t.replace(site, t.find('\n', site) - site, "OFFSET 0 8e149 0");
    cases.push_back(At("end_site_overflow.bvh", t, LineOf(t, site)));
  }
  // The root position in a frame (value 0: Xposition) and a rotation-only joint's
  // neighbour: 1e308 and 1e151 both go beyond the bound.
  for (int row : {0, 1}) {
    for (const std::string v : {"1e308", "-1e151"}) {
      const size_t start = FrameRowStart(real, row);
      const auto [b, e] = ValueRange(real, start, 0);
      std::string t = real;
      t.replace(b, e - b, v);
      cases.push_back(At("root_position_" + v + "_row" + std::to_string(row) + ".bvh", t, LineOf(t, start)));
    }
  }
  return cases;
}

std::vector<BadBvh> CountCases(const std::string& real) {
  std::vector<BadBvh> cases;
  const size_t frames = real.find("Frames:");
  const size_t value = real.find_first_not_of(" \t", frames + 7);
  const size_t value_end = real.find_first_of("\r\n", value);
  const int line = LineOf(real, frames);
  for (const std::string n : {"1000000000", "1000000000000", "99999999999999999999999", "-1", "2.5", "", "x"}) {
    std::string t = real;
    t.replace(value, value_end - value, n);
    // A missing or non-numeric count may be reported on the next line (the reader looked
    // for a number and found "Frame Time:").
    cases.push_back({"frames_" + (n.empty() ? std::string("missing") : n) + ".bvh", t, line, line + 1});
  }
  // CHANNELS counts that lie, including ones a reader might reserve() before checking.
  const size_t channels = real.find("CHANNELS 3", real.find("JOINT"));
  const int channels_line = LineOf(real, channels);
  for (const std::string n : {"4", "2", "0x3", "-3", "100000000", "2147483648", "99999999999999999999"}) {
    std::string t = real;
    t.replace(channels + 9, 1, n);
    // A count larger than the names present makes the reader meet the next line's keyword.
    cases.push_back({"channels_" + n + ".bvh", t, channels_line, channels_line + 1});
  }
  {
    std::string t = real;
    t.replace(t.find("Zrotation", channels), 9, "Wrotation");
    cases.push_back(At("channel_unknown.bvh", t, channels_line));
  }
  {
    std::string t = real;
    const size_t offset = t.find("OFFSET", t.find("JOINT"));
    const size_t eol = t.find('\n', offset);
    t.replace(offset, eol - offset, "OFFSET 1.0 2.0");
    cases.push_back({"offset_two_values.bvh", t, LineOf(t, offset), LineOf(t, offset) + 1});
  }
  {  // an extra closing brace before MOTION
    std::string t = real;
    t.insert(t.find("MOTION"), "}\n");
    cases.push_back(At("unbalanced_close.bvh", t, LineOf(t, t.find("MOTION")) - 1));
  }
  return cases;
}

// ROOT j0 { JOINT j1 { ... JOINT j(depth-1) { End Site ... } ... } }, one frame of zeros.
std::string DeepHierarchy(int depth) {
  std::string t = "HIERARCHY\n";
  for (int i = 0; i < depth; ++i) {
    t += (i == 0 ? "ROOT j" : "JOINT j") + std::to_string(i) + "\n{\nOFFSET 0 1 0\nCHANNELS 3 Zrotation Xrotation Yrotation\n";
  }
  t += "End Site\n{\nOFFSET 0 1 0\n}\n";
  for (int i = 0; i < depth; ++i) t += "}\n";
  t += "MOTION\nFrames: 1\nFrame Time: 0.033333\n";
  for (int i = 0; i < depth; ++i) t += i ? " 0 0 0" : "0 0 0";
  t += "\n";
  return t;
}

// A root with `children` leaf joints.
std::string WideHierarchy(int children) {
  std::string t = "HIERARCHY\nROOT Hips\n{\nOFFSET 0 0 0\nCHANNELS 3 Zrotation Xrotation Yrotation\n";
  for (int i = 0; i < children; ++i) {
    t += "JOINT j" + std::to_string(i) + "\n{\nOFFSET 1 0 0\nCHANNELS 3 Zrotation Xrotation Yrotation\n"
         "End Site\n{\nOFFSET 1 0 0\n}\n}\n";
  }
  t += "}\nMOTION\nFrames: 1\nFrame Time: 0.033333\n";
  for (int i = 0; i <= children; ++i) t += i ? " 0 0 0" : "0 0 0";
  t += "\n";
  return t;
}

std::vector<BadBvh> StructureCases(const std::string& real) {
  std::vector<BadBvh> cases;
  cases.push_back({"deep_100000.bvh", DeepHierarchy(100000)});
  cases.push_back({"wide_50000.bvh", WideHierarchy(50000)});
  cases.push_back({"empty.bvh", ""});
  cases.push_back({"only_whitespace.bvh", " \n\t\r\n\n"});
  cases.push_back({"only_bom.bvh", "\xEF\xBB\xBF"});
  cases.push_back(At("nul_in_header.bvh", real.substr(0, 20) + std::string(1, '\0') + real.substr(21), 3));
  // Not UTF-8: a lone continuation byte, a cut 2-byte sequence, Latin-1, an overlong '/'.
  const std::vector<std::string> bad_names = {"Hips\x80", "Hips\xC3", "H\xFC" "fte", "Hips\xC0\xAF"};
  for (size_t k = 0; k < bad_names.size(); ++k) {
    std::string t = real;
    const size_t pos = t.find("JOINT Chest");
    t.replace(pos + 6, 5, bad_names[k]);
    cases.push_back(At("name_not_utf8_" + std::to_string(k) + ".bvh", t, LineOf(t, pos)));
  }
  // Binary data named .bvh: a real GLB, and reproducible random bytes.
  cases.push_back({"glb_renamed.bvh", ReadFile(SharedDataset("gltf/raylib_cc0/girl.glb"))});
  std::mt19937 rng(8);
  std::string noise(64 * 1024, '\0');
  for (char& c : noise) c = static_cast<char>(rng() & 0xFF);
  cases.push_back({"random_bytes.bvh", noise});
  cases.push_back({"hierarchy_then_noise.bvh", "HIERARCHY\nROOT Hips\n{\n" + noise});
  // A 100 KB joint name with no '{' after it: the message must not quote all of it.
  cases.push_back({"long_name_no_brace.bvh", "HIERARCHY\nROOT " + std::string(100000, 'A') + "\nOFFSET 0 0 0\n", 2, 3});
  // A terminal escape sequence where a keyword should be.
  cases.push_back(At("escape_sequence.bvh", "HIERARCHY\nROOT Hips\n{\n\x1b]0;owned\x07 0 0 0\n}\n", 4));
  return cases;
}

class BadBvhCorpus : public ::testing::Test {
 protected:
  void SetUp() override {
    real_ = ReadFile(SharedDataset("bvh/biovision_classic/example1.bvh"));
    ASSERT_GT(real_.size(), 1000u) << "needs ../shared/datasets";
  }

  // `info` and `clean` (default output name) on one case; nothing may appear beside it.
  void Check(const BadBvh& c) {
    TempDir dir;
    const std::string path = dir.File(c.name);
    WriteFile(path, c.contents);
    KeepForMeasurement(path, {"info", "{}"});
    ExpectBadInput(RunCli({"info", path}), path, c.line_lo, c.line_hi, true, "info " + c.name);
    ExpectBadInput(RunCli({"info", path, "--json"}), path, c.line_lo, c.line_hi, true, "info --json " + c.name);
    ExpectBadInput(RunCli({"clean", path}), path, c.line_lo, c.line_hi, false, "clean " + c.name);
    ExpectBadInput(RunCli({"clean", path, "-o", dir.File("out.bvh")}), path, c.line_lo, c.line_hi, false,
                   "clean -o " + c.name);
    EXPECT_EQ(ListDir(dir.path()), std::vector<std::string>{c.name}) << "output or temp file left by " << c.name;
    EXPECT_EQ(ReadFile(path), c.contents) << "input changed";
  }

  std::string real_;
};

TEST_F(BadBvhCorpus, TheRealFileItselfIsAccepted) {
  // The corpus is only meaningful if its source passes: this guards the generator.
  TempDir dir;
  const std::string path = dir.File("example1.bvh");
  WriteFile(path, real_);
  const CliResult r = RunCli({"info", path});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("LeftUpArm"), std::string::npos);
}

TEST_F(BadBvhCorpus, TruncatedAtEverySectionBoundary) {
  const std::vector<BadBvh> cases = TruncationCases(real_);
  // 18 joints give well over 100 distinct cut points; fewer means the generator broke.
  EXPECT_GT(cases.size(), 100u);
  for (const BadBvh& c : cases) Check(c);
}

TEST_F(BadBvhCorpus, CutAtARowBoundaryLoadsTheCompleteRowsWithAWarning) {
  // Zero and one of the two declared rows.
  for (int rows : {0, 1}) {
    SCOPED_TRACE(rows);
    TempDir dir;
    const std::string path = dir.File("rows.bvh");
    WriteFile(path, real_.substr(0, FrameRowStart(real_, rows)));
    const CliResult r = RunCli({"info", path, "--json"});
    EXPECT_EQ(r.exit_code, 0) << r.err;
    EXPECT_NE(r.out.find("\"frames\":" + std::to_string(rows)), std::string::npos) << r.out;
    EXPECT_NE(r.err.find("warning"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("Frames: 2"), std::string::npos) << "the warning names the declared count: " << r.err;
  }
}

TEST_F(BadBvhCorpus, FrameRowsShortLongAndNonFinite) {
  for (const BadBvh& c : FrameValueCases(real_)) Check(c);
}

TEST_F(BadBvhCorpus, NumbersWhoseSumsOrSquaresOverflow) {
  for (const BadBvh& c : NumericRangeCases(real_)) Check(c);
}

TEST_F(BadBvhCorpus, NumbersWithinTheBoundsLoad) {
  // The edges of the ranges load: OFFSETs and positions near 1e100, frame times 1e-6 and 3600 s.
  int line = 0;
  std::string t = WithOffset(real_, "JOINT Chest", "0 1e100 0", &line);
  const size_t start = FrameRowStart(t, 1);
  const auto [b, e] = ValueRange(t, start, 0);
  t.replace(b, e - b, "-1e100");
  for (const std::string ft : {"0.000001", "3600"}) {
    SCOPED_TRACE(ft);
    std::string u = t;
    const size_t pos = u.find("Frame Time:");
    const size_t value = u.find_first_not_of(" \t", pos + 11);
    u.replace(value, u.find_first_of("\r\n", value) - value, ft);
    TempDir dir;
    WriteFile(dir.File("in_range.bvh"), u);
    const CliResult r = RunCli({"info", dir.File("in_range.bvh")});
    EXPECT_EQ(r.exit_code, 0) << r.err;
  }
}

// The solver and the writers behind the reader: a file the reader refuses never gets
// to Ceres (it aborted with exit 134 before), for solve, retarget and batch alike.
TEST_F(BadBvhCorpus, OverflowingOffsetsStopBeforeTheSolver) {
  int line = 0, second = 0;
  std::string t = WithOffset(real_, "JOINT Chest", "0 1e308 0", &line);
  t = WithOffset(t, "JOINT Neck", "0 1e308 0", &second);
  TempDir dir;
  const std::string path = dir.File("overflow.bvh");
  WriteFile(path, t);
  const std::string bvh_target = SharedDataset("bvh/biovision_classic/example1.bvh");
  const std::string glb_target = SharedDataset("gltf/quaternius_cc0/RobotExpressive_robot.glb");
  ExpectBadInput(RunCli({"solve", path, bvh_target, "-o", dir.File("out.cfg")}), path, line, line, false, "solve");
  ExpectBadInput(RunCli({"retarget", path, bvh_target, "-o", dir.File("out.bvh")}), path, line, line, false,
                 "retarget .bvh");
  ExpectBadInput(RunCli({"retarget", path, glb_target, "-o", dir.File("out.glb")}), path, line, line, false,
                 "retarget .glb");
  EXPECT_EQ(ListDir(dir.path()), std::vector<std::string>{"overflow.bvh"});
}

TEST_F(BadBvhCorpus, ValuesBeyondFloat32AreRefusedByFloatOutputs) {
  // Root Xposition 1e41 at frame 1: within the reader's bound (a double holds it, and
  // .bvh output writes it), but glTF and DSQ store float32 and would write Infinity.
  const size_t start = FrameRowStart(real_, 1);
  const auto [b, e] = ValueRange(real_, start, 0);
  std::string t = real_;
  t.replace(b, e - b, "1e41");
  TempDir dir;
  const std::string path = dir.File("far.bvh");
  WriteFile(path, t);
  const std::string glb_target = SharedDataset("gltf/quaternius_cc0/RobotExpressive_robot.glb");
  for (const std::string ext : {".glb", ".gltf", ".dsq"}) {
    SCOPED_TRACE(ext);
    const std::string out = dir.File("out" + ext);
    const CliResult r = RunCli({"retarget", path, glb_target, "-o", out, "--scale", "1"});
    ExpectBadInput(r, out, 0, 0, false, "retarget " + ext);
    // Names the node (which one moves farthest first depends on the rig's detached
    // IK feet) and the frame, and the number type.
    EXPECT_TRUE(std::regex_search(r.err, std::regex("node [0-9]+ \\('[^']+'\\) at frame 1:"))) << r.err;
    EXPECT_TRUE(r.err.find("float32") != std::string::npos || r.err.find("F32") != std::string::npos) << r.err;
  }
  EXPECT_EQ(ListDir(dir.path()), std::vector<std::string>{"far.bvh"});
  const CliResult r = RunCli({"retarget", path, glb_target, "-o", dir.File("out.bvh"), "--scale", "1"});
  EXPECT_EQ(r.exit_code, 0) << ".bvh output holds doubles: " << r.err;
}

TEST_F(BadBvhCorpus, LyingCounts) {
  for (const BadBvh& c : CountCases(real_)) Check(c);
}

TEST_F(BadBvhCorpus, StructureAndEncoding) {
  for (const BadBvh& c : StructureCases(real_)) Check(c);
}

TEST_F(BadBvhCorpus, PeakMemoryOfEveryCaseUnderBound) {
  // Runs last in this file (gtest keeps declaration order): covers every child so far.
  if (SanitizerBuild()) GTEST_SKIP() << "sanitizer allocators inflate RSS";
  EXPECT_LT(MaxChildRssMiB(), kBadInputRssBoundMiB);
}

TEST(BadBvhDuplicateNames, LoadWithAWarningNamingBoth) {
  const std::string real = ReadFile(SharedDataset("bvh/biovision_classic/example1.bvh"));
  ASSERT_FALSE(real.empty());
  std::string t = real;
  // Rename the right arm chain's first joint to the left one's name.
  const size_t right = t.find("JOINT RightCollar");
  ASSERT_NE(right, std::string::npos);
  t.replace(right + 6, 11, "LeftCollar");
  TempDir dir;
  const std::string path = dir.File("duplicate.bvh");
  WriteFile(path, t);
  const CliResult r = RunCli({"info", path});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  const std::string all = r.out + r.err;
  EXPECT_NE(all.find("duplicate"), std::string::npos) << all;
  EXPECT_NE(all.find("LeftCollar"), std::string::npos);
  const std::string first_line = std::to_string(LineOf(t, t.find("JOINT LeftCollar")));
  const std::string second_line = std::to_string(LineOf(t, right));
  EXPECT_NE(r.err.find(second_line), std::string::npos) << "the warning names the second line: " << r.err;
  EXPECT_NE(r.err.find(first_line), std::string::npos) << "and the first: " << r.err;
}

}  // namespace
}  // namespace bvhfit::testing
