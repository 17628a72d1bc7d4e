// `bvhfit render` end to end: PNG and GIF outputs decode with the requested size and frame
// count; every bad input exits 2 with a message and leaves no output behind.
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "tests/render_test_util.h"
#include "tests/test_util.h"

namespace bvhfit::render {
namespace {

using bvhfit::testing::CliResult;
using bvhfit::testing::FileExists;
using bvhfit::testing::ReadFile;
using bvhfit::testing::RunCli;
using bvhfit::testing::SharedDataset;
using bvhfit::testing::TempDir;
using bvhfit::testing::WriteFile;

std::string Cmu() { return SharedDataset("bvh/assimp_cmu/01_01.bvh"); }

// 31 lines i;i with zero Eulers: CMU 01_01 onto its own skeleton.
std::string IdentityCfgText() {
  std::string text = "# identity cfg for the render tests\n";
  for (int i = 0; i < 31; ++i) text += std::to_string(i) + ";" + std::to_string(i) + ";(0,0,0);(0,0,0);(0,0,0);(0,0,0);\n";
  return text;
}

DrawnTrack Band(const Image& image, double y0, double y1) {
  DrawnTrack band;
  band.x0 = 0;
  band.x1 = image.width;
  band.y0 = y0;
  band.y1 = y1;
  return band;
}

TEST(RenderCli, PngWithCfgHasRequestedSizeAndBothRowsDrawn) {
  TempDir dir;
  WriteFile(dir.File("id.cfg"), IdentityCfgText());
  const CliResult r = RunCli({"render", Cmu(), Cmu(), "--cfg", dir.File("id.cfg"), "-o", dir.File("out.png"),
                              "--size", "1000x420", "--frames", "0:800:100", "--view", "three-quarter"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  Image image;
  ASSERT_TRUE(DecodePng(ReadFile(dir.File("out.png")), &image));
  EXPECT_EQ(image.width, 1000);
  EXPECT_EQ(image.height, 420);
  // Two rows below a title band: each half of the picture holds both side colours.
  for (const DrawnTrack& half : {Band(image, 30, 210), Band(image, 230, 420)}) {
    EXPECT_GT(CountColour(image, half, kLeftColour), 50) << half.y0;
    EXPECT_GT(CountColour(image, half, kRightColour), 50) << half.y0;
  }
}

TEST(RenderCli, RetargetedOutputAndSourceAloneDraw) {
  TempDir dir;
  CliResult r = RunCli({"render", Cmu(), Cmu(), "-o", dir.File("pair.png"), "--size", "800x400"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  Image image;
  ASSERT_TRUE(DecodePng(ReadFile(dir.File("pair.png")), &image));
  EXPECT_EQ(image.width, 800);
  EXPECT_GT(CountColour(image, Band(image, 230, 400), kLeftColour), 50) << "output row";
  r = RunCli({"render", Cmu(), "-o", dir.File("alone.png"), "--view", "side"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  ASSERT_TRUE(DecodePng(ReadFile(dir.File("alone.png")), &image));
  EXPECT_EQ(image.width, 1400);  // the documented default for one row: 1400x320
  EXPECT_EQ(image.height, 320);
}

TEST(RenderCli, GifHasRequestedFramesAndDelay) {
  TempDir dir;
  WriteFile(dir.File("id.cfg"), IdentityCfgText());
  // Frames 0, 10, ..., 110: 12 GIF frames at --fps 10, i.e. 10/100 s each.
  CliResult r = RunCli({"render", Cmu(), Cmu(), "--cfg", dir.File("id.cfg"), "-o", dir.File("a.gif"), "--frames",
                        "0:120:10", "--size", "320x200", "--fps", "10"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  std::string bytes = ReadFile(dir.File("a.gif"));
  GifReader reader;
  GifFileType* gif = SlurpGif(bytes, &reader);
  ASSERT_NE(gif, nullptr);
  EXPECT_EQ(gif->ImageCount, 12);
  EXPECT_EQ(gif->SWidth, 320);
  EXPECT_EQ(gif->SHeight, 200);
  GraphicsControlBlock gcb;
  ASSERT_EQ(DGifSavedExtensionToGCB(gif, 5, &gcb), GIF_OK);
  EXPECT_EQ(gcb.DelayTime, 10);
  int error = 0;
  DGifCloseFile(gif, &error);

  // The clip's own rate: 120 fps sampled every 6th frame plays at 20 GIF frames a second,
  // 5/100 s each.
  r = RunCli({"render", Cmu(), "-o", dir.File("b.gif"), "--frames", "0:60:6", "--size", "200x200"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  bytes = ReadFile(dir.File("b.gif"));
  gif = SlurpGif(bytes, &reader);
  ASSERT_NE(gif, nullptr);
  EXPECT_EQ(gif->ImageCount, 10);
  ASSERT_EQ(DGifSavedExtensionToGCB(gif, 3, &gcb), GIF_OK);
  EXPECT_EQ(gcb.DelayTime, 5);
  DGifCloseFile(gif, &error);

  // The fastest rate a GIF plays, 50 fps: 2/100 s per frame.
  r = RunCli({"render", Cmu(), "-o", dir.File("c.gif"), "--frames", "0:60:6", "--size", "200x200", "--fps", "50"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  bytes = ReadFile(dir.File("c.gif"));
  gif = SlurpGif(bytes, &reader);
  ASSERT_NE(gif, nullptr);
  ASSERT_EQ(DGifSavedExtensionToGCB(gif, 3, &gcb), GIF_OK);
  EXPECT_EQ(gcb.DelayTime, 2);
  DGifCloseFile(gif, &error);
}

TEST(RenderCli, BadInputExitsTwoAndWritesNothing) {
  TempDir dir;
  WriteFile(dir.File("id.cfg"), IdentityCfgText());
  WriteFile(dir.File("far.cfg"), "# bad\n0;0;(0,0,0);(0,0,0);(0,0,0);(0,0,0);\n1;999;(0,0,0);(0,0,0);(0,0,0);(0,0,0);\n");
  WriteFile(dir.File("cut.bvh"), ReadFile(Cmu()).substr(0, 900));
  WriteFile(dir.File("copy.bvh"), ReadFile(Cmu()));
  const std::string out = dir.File("out.png");
  const std::string robot = SharedDataset("gltf/quaternius_cc0/RobotExpressive_robot.glb");
  struct Case {
    std::vector<std::string> args;
    std::string expect;  // part of the message
  };
  const std::vector<Case> cases = {
      {{"render", dir.File("missing.bvh"), "-o", out}, "missing.bvh"},
      {{"render", dir.File("cut.bvh"), "-o", out}, "cut.bvh"},
      {{"render", Cmu(), "-o", out, "--view", "sideways"}, "--view"},
      {{"render", Cmu(), "-o", out, "--frames", "10:5"}, "--frames"},
      {{"render", Cmu(), "-o", out, "--frames", "1:x"}, "--frames"},
      {{"render", Cmu(), "-o", out, "--size", "10x"}, "--size"},
      {{"render", Cmu(), "-o", out, "--size", "20x20"}, "--size"},
      {{"render", Cmu(), "-o", dir.File("out.jpg")}, ".png or .gif"},
      {{"render", Cmu(), Cmu(), "--cfg", dir.File("far.cfg"), "-o", out}, "far.cfg"},
      {{"render", Cmu(), "--cfg", dir.File("id.cfg"), "-o", out}, "TARGET"},
      {{"render", Cmu(), robot, "-o", out}, "--cfg"},
      {{"render", Cmu(), Cmu(), "--cfg", dir.File("id.cfg"), "--target-up", "w", "-o", out}, "--target-up"},
      {{"render", Cmu(), "-o", out, "--frames", "0:2752:1"}, "--frames"},  // 2752 cells do not fit
      // GIF rates: not a number, not positive, or beyond what GIF delays (1/100 s) play.
      {{"render", Cmu(), "-o", dir.File("out.gif"), "--fps", "0"}, "--fps"},
      {{"render", Cmu(), "-o", dir.File("out.gif"), "--fps", "nan"}, "--fps"},
      {{"render", Cmu(), "-o", dir.File("out.gif"), "--fps", "inf"}, "--fps"},
      {{"render", Cmu(), "-o", dir.File("out.gif"), "--fps", "-5"}, "--fps"},
      {{"render", Cmu(), "-o", dir.File("out.gif"), "--fps", "51"}, "--fps"},
      {{"render", Cmu(), "-o", dir.File("out.gif"), "--fps", "1e9"}, "--fps"},
      {{"render", Cmu(), "-o", dir.File("out.gif"), "--fps", "0.001"}, "--fps"},
  };
  for (const Case& c : cases) {
    const CliResult r = RunCli(c.args);
    std::string joined;
    for (const std::string& a : c.args) joined += a + " ";
    EXPECT_EQ(r.exit_code, 2) << joined << "\n" << r.err;
    EXPECT_NE(r.err.find(c.expect), std::string::npos) << joined << "\n" << r.err;
    EXPECT_FALSE(FileExists(out)) << joined;
    EXPECT_FALSE(FileExists(dir.File("out.jpg"))) << joined;
    EXPECT_FALSE(FileExists(dir.File("out.gif"))) << joined;
  }
  // -o naming an input is refused and the input stays as it was.
  const std::string before = ReadFile(dir.File("copy.bvh"));
  const CliResult r = RunCli({"render", dir.File("copy.bvh"), "-o", dir.File("copy.bvh")});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_EQ(ReadFile(dir.File("copy.bvh")), before);
}

TEST(RenderCli, FailedRunLeavesAnEarlierOutputUntouched) {
  TempDir dir;
  WriteFile(dir.File("far.cfg"), "# bad\n0;999;(0,0,0);(0,0,0);(0,0,0);(0,0,0);\n");
  ASSERT_EQ(RunCli({"render", Cmu(), "-o", dir.File("keep.png"), "--size", "400x200"}).exit_code, 0);
  const std::string before = ReadFile(dir.File("keep.png"));
  EXPECT_EQ(RunCli({"render", Cmu(), Cmu(), "--cfg", dir.File("far.cfg"), "-o", dir.File("keep.png")}).exit_code, 2);
  EXPECT_EQ(ReadFile(dir.File("keep.png")), before);
}

}  // namespace
}  // namespace bvhfit::render
