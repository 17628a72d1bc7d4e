// `bvhfit info|clean|crop` through the real binary: exit codes, JSON shape, default output
// names, refusing to overwrite the input, and no output file after a failure.
#include <filesystem>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "src/bvh.h"
#include "tests/test_util.h"

namespace bvhfit {
namespace {

using testing::CliResult;
using testing::FileExists;
using testing::ReadFile;
using testing::RunCli;
using testing::SharedDataset;
using testing::TempDir;
using testing::WriteFile;
namespace fs = std::filesystem;

const char* kExample1 = "bvh/biovision_classic/example1.bvh";

int CountFiles(const std::string& dir) {
  int n = 0;
  for (const auto& entry : fs::directory_iterator(dir)) n += entry.is_regular_file() ? 1 : 0;
  return n;
}

// A copy of a real file in a fresh folder, so default outputs land beside it.
std::string CopyInto(const TempDir& dir, const std::string& relative) {
  const std::string path = dir.File(fs::path(relative).filename().string());
  WriteFile(path, ReadFile(SharedDataset(relative)));
  return path;
}

TEST(CliBvh, InfoTextListsEveryJoint) {
  const CliResult r = RunCli({"info", SharedDataset(kExample1)});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("18 joints"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("   17     16 RightFoot offset(0, -17.14, 0) channels 3 Zrotation Xrotation Yrotation\n"),
            std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("frames: 2\n"), std::string::npos);
  EXPECT_NE(r.out.find("frame time: 0.033333 s"), std::string::npos);
  EXPECT_NE(r.out.find("up axis (guess): +Y"), std::string::npos);
  EXPECT_NE(r.out.find("position mode: "), std::string::npos);
}

TEST(CliBvh, InfoJsonShape) {
  const CliResult r = RunCli({"info", SharedDataset(kExample1), "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json j = nlohmann::json::parse(r.out);
  EXPECT_EQ(r.out.rfind("{\"format\":\"bvh\",\"joints\":[{\"index\":0,\"name\":\"Hips\",\"parent\":-1,", 0), 0u) << r.out;
  EXPECT_EQ(j["format"], "bvh");
  ASSERT_EQ(j["joints"].size(), 18u);
  EXPECT_EQ(j["frames"], 2);
  EXPECT_EQ(j["frame_time"], 0.033333);
  const auto& hand = j["joints"][7];
  EXPECT_EQ(hand["index"], 7);
  EXPECT_EQ(hand["name"], "LeftHand");
  EXPECT_EQ(hand["parent"], 6);
  EXPECT_EQ(hand["offset"], nlohmann::json::array({0.0, -9.93, 0.0}));
  EXPECT_EQ(hand["channels"], nlohmann::json::array({"Zrotation", "Xrotation", "Yrotation"}));
  // Rest world position of LeftHand by hand: Chest 5.21 + LeftCollar (1.12, 16.23, 1.87)
  // + LeftUpArm (5.54, 0, 0) + LeftLowArm (0, -11.96, 0) + LeftHand (0, -9.93, 0).
  const auto& p = hand["rest_world_position"];
  EXPECT_NEAR(p[0].get<double>(), 6.66, 1e-9);
  EXPECT_NEAR(p[1].get<double>(), 5.21 + 16.23 - 11.96 - 9.93, 1e-9);
  EXPECT_NEAR(p[2].get<double>(), 1.87, 1e-9);
  EXPECT_EQ(j["position_mode"], "add");
}

TEST(CliBvh, InfoPositionModeDetectedAndForced) {
  const std::string bandai = SharedDataset("bvh/bandai_namco/dataset-1_walk_normal_002.bvh");
  CliResult r = RunCli({"info", bandai});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("position mode: replace (detected from the data)"), std::string::npos) << r.out;
  r = RunCli({"info", bandai, "--position-mode", "add"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("position mode: add (forced by --position-mode)"), std::string::npos) << r.out;
  r = RunCli({"info", bandai, "--position-mode", "sideways"});
  EXPECT_EQ(r.exit_code, 2);
}

TEST(CliBvh, InfoBadInputExitsTwoAndNamesTheLine) {
  TempDir dir;
  const std::string bad = dir.File("bad.bvh");
  WriteFile(bad, "HIERARCHY\nROOT a\n{\nOFFSET 0 0 0\nCHANNELS 3 Xrotation Yrotation Qrotation\n}\n");
  const CliResult r = RunCli({"info", bad});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find(bad + ":5:32: expected a channel name"), std::string::npos) << r.err;
  EXPECT_TRUE(r.out.empty());
  EXPECT_EQ(RunCli({"info", dir.File("missing.bvh")}).exit_code, 2);
}

TEST(CliBvh, InfoNonUtf8NamesAreRefusedAndControlBytesEscaped) {
  TempDir dir;
  // Latin-1 'e acute' is not UTF-8: refused with the line, and the message itself must not
  // carry the raw bytes (or the escape sequence) to the terminal.
  const std::string latin1 = dir.File("latin1.bvh");
  WriteFile(latin1, "HIERARCHY\nROOT H\xe9\x1b[31m\n{\nOFFSET 0 0 0\nCHANNELS 3 Xrotation Yrotation Zrotation\n}\n"
                    "MOTION\nFrames: 1\nFrame Time: 0.1\n0 0 0\n");
  CliResult r = RunCli({"info", latin1, "--json"});
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_NE(r.err.find(latin1 + ":2:"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("UTF-8"), std::string::npos) << r.err;
  EXPECT_EQ(r.err.find('\x1b'), std::string::npos) << "an escape sequence reached the terminal";
  EXPECT_TRUE(r.out.empty());
  // Valid UTF-8 with a control byte loads; the table escapes it.
  const std::string escape = dir.File("escape.bvh");
  WriteFile(escape, "HIERARCHY\nROOT H\x1b[31m\n{\nOFFSET 0 0 0\nCHANNELS 3 Xrotation Yrotation Zrotation\n}\n"
                    "MOTION\nFrames: 1\nFrame Time: 0.1\n0 0 0\n");
  r = RunCli({"info", escape, "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(nlohmann::json::parse(r.out)["joints"].size(), 1u);
  r = RunCli({"info", escape});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.out.find('\x1b'), std::string::npos) << "an escape sequence reached the terminal";
  EXPECT_NE(r.out.find("H\\x1b[31m"), std::string::npos) << r.out;
}

TEST(CliBvh, InfoGltfRig) {
  const CliResult r = RunCli({"info", SharedDataset("gltf/quaternius_cc0/RobotExpressive_robot.glb"), "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["format"], "gltf");
  ASSERT_GE(j["joints"].size(), 43u);  // 43 skin joints plus their non-joint ancestors
  for (const auto& node : j["joints"]) {
    ASSERT_EQ(node["rest_rotation"].size(), 4u);
    double norm2 = 0;
    for (const auto& c : node["rest_rotation"]) norm2 += c.get<double>() * c.get<double>();
    EXPECT_NEAR(norm2, 1.0, 1e-6) << node["name"];
    EXPECT_LT(node["parent"].get<int>(), node["index"].get<int>());
    EXPECT_EQ(node["rest_world_position"].size(), 3u);
  }
}

TEST(CliBvh, CleanWritesNewFileBesideInputAndNeverTheInput) {
  TempDir dir;
  const std::string in = CopyInto(dir, kExample1);
  const std::string before = ReadFile(in);
  CliResult r = RunCli({"clean", in});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::string out = dir.File("example1.new.bvh");
  ASSERT_TRUE(FileExists(out));
  EXPECT_EQ(ReadFile(in), before);
  EXPECT_NE(r.out.find("bytes: " + std::to_string(before.size()) + " -> " + std::to_string(ReadFile(out).size())),
            std::string::npos)
      << r.out;
  RawBvh cleaned;
  ASSERT_TRUE(ReadBvhFile(out, {}, &cleaned));
  EXPECT_EQ(cleaned.num_joints(), 18);
  EXPECT_EQ(cleaned.num_frames, 2);

  r = RunCli({"clean", in, "-o", in});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("would overwrite the input"), std::string::npos) << r.err;
  EXPECT_EQ(ReadFile(in), before);
  // The same file through another spelling of its path.
  r = RunCli({"clean", in, "-o", dir.path() + "/./example1.bvh"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_EQ(ReadFile(in), before);
}

TEST(CliBvh, CleanOptionsChangeTheOutput) {
  TempDir dir;
  const std::string in = CopyInto(dir, "bvh/makehuman_rigs/tpose_default163.bvh");
  ASSERT_EQ(RunCli({"clean", in, "-o", dir.File("d1.bvh"), "--decimals", "1"}).exit_code, 0);
  ASSERT_EQ(RunCli({"clean", in, "-o", dir.File("d5.bvh"), "--decimals", "5"}).exit_code, 0);
  EXPECT_LT(ReadFile(dir.File("d1.bvh")).size(), ReadFile(dir.File("d5.bvh")).size());
  ASSERT_EQ(RunCli({"clean", in, "-o", dir.File("keep.bvh"), "--keep-positions"}).exit_code, 0);
  RawBvh keep, dropped;
  ASSERT_TRUE(ReadBvhFile(dir.File("keep.bvh"), {}, &keep));
  ASSERT_TRUE(ReadBvhFile(dir.File("d5.bvh"), {}, &dropped));
  EXPECT_GT(keep.num_columns, dropped.num_columns);
  EXPECT_EQ(RunCli({"clean", in, "-o", dir.File("x.bvh"), "--decimals", "-2"}).exit_code, 2);
  EXPECT_FALSE(FileExists(dir.File("x.bvh")));
}

TEST(CliBvh, FailuresWriteNoOutput) {
  TempDir dir;
  const std::string truncated = dir.File("truncated.bvh");
  const std::string text = ReadFile(SharedDataset(kExample1));
  WriteFile(truncated, text.substr(0, text.size() - 40));
  CliResult r = RunCli({"clean", truncated});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find(truncated + ":"), std::string::npos) << r.err;
  r = RunCli({"clean", truncated, "-o", dir.File("out.bvh")});
  EXPECT_EQ(r.exit_code, 2);
  r = RunCli({"crop", truncated, "--frames", "0:0"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_EQ(CountFiles(dir.path()), 1) << "a failed run left a file behind";
}

TEST(CliBvh, CropKeepsTheRangeExactly) {
  TempDir dir;
  const std::string in = CopyInto(dir, "bvh/assimp_cmu/01_01.bvh");
  CliResult r = RunCli({"crop", in, "--frames", "100:149"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  RawBvh original, cropped;
  ASSERT_TRUE(ReadBvhFile(in, {}, &original));
  ASSERT_TRUE(ReadBvhFile(dir.File("01_01.crop.bvh"), {}, &cropped));
  ASSERT_EQ(cropped.num_frames, 50);
  EXPECT_EQ(cropped.frame_time_s, original.frame_time_s);
  for (int c = 0; c < original.num_columns; ++c) {
    ASSERT_EQ(cropped.Row(0)[c], original.Row(100)[c]);
    ASSERT_EQ(cropped.Row(49)[c], original.Row(149)[c]);
  }
  r = RunCli({"crop", in, "--frames", "10:2752", "-o", dir.File("bad.bvh")});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("2752 frames"), std::string::npos) << r.err;
  EXPECT_FALSE(FileExists(dir.File("bad.bvh")));
  EXPECT_EQ(RunCli({"crop", in, "--frames", "0:1", "-o", in}).exit_code, 2);
  EXPECT_EQ(RunCli({"crop", in}).exit_code, 2);  // --frames is required
}

}  // namespace
}  // namespace bvhfit
