// Hostile glTF/GLB rigs (issue 15, items 2, 8, 18, 20, 21) and two tolerated quirks
// (issue 14: a BIN chunk longer than buffers[0], the .vrm name). Every bad file is made
// here in a temp folder from the shared rigs or from scratch, and goes through the CLI:
// exit 2, one message naming the file (and where it went wrong), no output.
#include <sys/stat.h>

#include <chrono>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "src/gltf_check.h"
#include "src/rig.h"
#include "tests/badinput_util.h"
#include "tests/test_util.h"

namespace bvhfit::testing {
namespace {

using nlohmann::json;
namespace fs = std::filesystem;

void AppendU32(std::string* s, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) s->push_back(static_cast<char>((v >> (8 * i)) & 0xFF));
}
std::uint32_t ReadU32(const std::string& s, size_t at) {
  std::uint32_t v = 0;
  for (int i = 0; i < 4; ++i) v |= static_cast<std::uint32_t>(static_cast<unsigned char>(s[at + i])) << (8 * i);
  return v;
}

// A GLB from JSON text and BIN bytes (both padded as the format wants; no BIN chunk when
// `bin` is empty).
std::string MakeGlb(std::string json_text, std::string bin, std::uint32_t version = 2) {
  while (json_text.size() % 4 != 0) json_text += ' ';
  while (bin.size() % 4 != 0) bin += '\0';
  std::string out = "glTF";
  AppendU32(&out, version);
  AppendU32(&out, static_cast<std::uint32_t>(12 + 8 + json_text.size() + (bin.empty() ? 0 : 8 + bin.size())));
  AppendU32(&out, static_cast<std::uint32_t>(json_text.size()));
  out += "JSON" + json_text;
  if (!bin.empty()) {
    AppendU32(&out, static_cast<std::uint32_t>(bin.size()));
    out += std::string("BIN\0", 4) + bin;
  }
  return out;
}
struct GlbParts {
  json gltf;
  std::string bin;
};
GlbParts ReadGlb(const std::string& bytes) {
  const std::uint32_t json_length = ReadU32(bytes, 12);
  GlbParts parts;
  parts.gltf = json::parse(bytes.substr(20, json_length));
  const size_t bin_header = 20 + json_length;
  parts.bin = bytes.substr(bin_header + 8, ReadU32(bytes, bin_header));
  return parts;
}

json SimpleSkin() { return json::parse(ReadFile(SharedDataset("gltf/synthetic_skins/SimpleSkin_bevy.gltf"))); }
json DemoRig() { return json::parse(ReadFile(SourcePath("datasets/demo_rig.gltf"))); }
std::string DemoWalk() { return SourcePath("datasets/walk_cmu31.bvh"); }

// --- item 2: nesting -----------------------------------------------------------------

// SimpleSkin (one line) with `levels` nested arrays in root.extras; the root object is
// level 1, so the arrays reach level levels + 1. Also returns the offset of the first '['.
std::string WithNestedExtras(int levels, size_t* first_bracket) {
  std::string text = SimpleSkin().dump();
  text.pop_back();  // the root's closing '}'
  text += ",\"extras\":";
  *first_bracket = text.size();
  text += std::string(levels, '[') + std::string(levels, ']') + "}";
  return text;
}

TEST(GltfNesting, TwentyThousandLevelsAreRefusedAtTheLineAndColumnWhereTheyPassTheLimit) {
  TempDir dir;
  size_t first = 0;
  const std::string text = WithNestedExtras(20000, &first);
  const std::string path = dir.File("deep.gltf");
  WriteFile(path, text);
  // The first bracket is level 2: the one at level kMaxGltfJsonDepth + 1 is refused.
  const size_t offset = first + kMaxGltfJsonDepth - 1;
  const std::string where = path + ":1:" + std::to_string(offset + 1) + ":";
  for (const std::vector<std::string>& args : std::vector<std::vector<std::string>>{{"info", path}, {"info", path, "--json"}}) {
    const CliResult r = RunCli(args);
    ExpectBadInput(r, path, 1, 1, true, args.back());
    EXPECT_NE(r.err.find(where), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("nested deeper than 64 levels"), std::string::npos) << r.err;
  }
  // The same JSON as a GLB's JSON chunk: the position inside the chunk, and the file byte.
  const std::string glb = dir.File("deep.glb");
  WriteFile(glb, MakeGlb(text, ""));
  const CliResult r = RunCli({"info", glb});
  ExpectBadInput(r, glb, 0, 0, true, "info deep.glb");
  EXPECT_NE(r.err.find(fmt::format("JSON chunk line 1, column {} (byte {} of the file)", offset + 1, offset + 20)),
            std::string::npos)
      << r.err;
  EXPECT_EQ(ListDir(dir.path()), (std::vector<std::string>{"deep.glb", "deep.gltf"}));
}

TEST(GltfNesting, BatchWithTheDeepRigAsTargetFailsCleanly) {
  TempDir dir;
  size_t first = 0;
  const std::string rig = dir.File("deep.gltf");
  WriteFile(rig, WithNestedExtras(20000, &first));
  fs::create_directories(dir.File("clips"));
  WriteFile(dir.File("clips/walk.bvh"), ReadFile(DemoWalk()));
  const CliResult r = RunCli({"batch", dir.File("clips"), "--target", rig, "-o", dir.File("out")});
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_NE(r.err.find(rig), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("nested deeper than 64 levels"), std::string::npos) << r.err;
}

TEST(GltfNesting, SixtyFourLevelsLoadAndStringsDoNotCount) {
  TempDir dir;
  size_t first = 0;
  const std::string path = dir.File("deep64.gltf");
  WriteFile(path, WithNestedExtras(kMaxGltfJsonDepth - 1, &first));
  CliResult r = RunCli({"info", path});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  // Brackets inside strings (with escaped quotes before them) are not nesting.
  json j = SimpleSkin();
  j["extras"] = {{"note", "\\\"" + std::string(5000, '[') + "\\\\"}};
  WriteFile(path, j.dump());
  r = RunCli({"info", path});
  EXPECT_EQ(r.exit_code, 0) << r.err;
}

// --- item 8: files outside the rig's folder --------------------------------------------

// ROOT/outside/{secret.txt, cm.bin} and the demo rig in ROOT/a/rig/ with its buffer 0
// (the whole mesh and skin) moved to ROOT/a/rig/demo.bin, so a file in the rig's folder
// is needed to load it at all. Outputs go to ROOT/out/.
class OutsideFiles : public ::testing::Test {
 protected:
  void SetUp() override {
    fs::create_directories(Dir("outside"));
    fs::create_directories(Dir("a/rig"));
    fs::create_directories(Dir("out"));
    secret_ = "TOP-SECRET-" + std::string(5000, 'S') + "-END";
    WriteFile(Dir("outside/secret.txt"), secret_);
    cm_bin_ = std::string(4321, 'C');
    WriteFile(Dir("outside/cm.bin"), cm_bin_);
    // Buffer 0 out of its data: uri into a file beside the rig: load the rig once with
    // bvhfit's own loader is not needed; the base64 is decoded here.
    rig_ = DemoRig();
    const std::string uri = rig_["buffers"][0]["uri"];
    WriteFile(Dir("a/rig/demo.bin"), DecodeBase64(uri.substr(uri.find(',') + 1)));
    rig_["buffers"][0]["uri"] = "demo.bin";
  }
  std::string Dir(const std::string& relative) const { return root_.File(relative); }
  std::string RigPath() const { return Dir("a/rig/rig.gltf"); }

  // Writes the rig with `edit` applied and retargets onto it into ROOT/out/.
  CliResult Retarget(const std::function<void(json&)>& edit) {
    json j = rig_;
    edit(j);
    WriteFile(RigPath(), j.dump());
    return RunCli({"retarget", DemoWalk(), RigPath(), "-o", Dir("out/walk.gltf")});
  }
  // Exit 2, the message names the rig and says nothing about the outside file.
  void ExpectRefusedAndNothingLeaks(const CliResult& r, const std::string& outside_file, const std::string& what) {
    SCOPED_TRACE(what);
    ExpectBadInput(r, RigPath(), 0, 0, false, what);
    EXPECT_NE(r.err.find("rig's folder"), std::string::npos) << r.err;
    std::error_code ec;
    const auto size = fs::file_size(outside_file, ec);
    if (!ec) EXPECT_EQ(r.err.find(std::to_string(size)), std::string::npos) << "size disclosed: " << r.err;
    EXPECT_EQ(r.err.find("TOP-SECRET"), std::string::npos) << r.err;
    EXPECT_EQ(r.out.find("TOP-SECRET"), std::string::npos);
    EXPECT_TRUE(ListDir(Dir("out")).empty()) << "output written";
  }

  TempDir root_;
  json rig_;
  std::string secret_, cm_bin_;
};

TEST_F(OutsideFiles, TheRigWithItsBufferInItsFolderRetargets) {
  const CliResult r = Retarget([](json&) {});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(FileExists(Dir("out/walk.gltf")));
}

TEST_F(OutsideFiles, ImageUriLeadingOutIsRefusedAndNeverEmbedded) {
  const CliResult r = Retarget([](json& j) { j["images"] = {{{"uri", "../../outside/secret.txt"}}}; });
  ExpectRefusedAndNothingLeaks(r, Dir("outside/secret.txt"), "image ../../outside/secret.txt");
}

TEST_F(OutsideFiles, PercentEncodedBufferUriLeadingOutIsRefused) {
  for (const std::string& uri : {std::string("%2e%2e/%2e%2e/outside/cm.bin"), std::string("%2E%2E%2F%2E%2E%2Foutside%2Fcm.bin"),
                                 std::string("../../outside/cm.bin"), std::string("./../../outside/cm.bin")}) {
    const CliResult r = Retarget([&](json& j) {
      j["buffers"].push_back({{"byteLength", 4321}, {"uri", uri}});
    });
    ExpectRefusedAndNothingLeaks(r, Dir("outside/cm.bin"), "buffer " + uri);
  }
}

TEST_F(OutsideFiles, EtcPasswdIsRefusedWithoutItsSize) {
  const CliResult r = Retarget([](json& j) {
    j["buffers"].push_back({{"byteLength", 1}, {"uri", "../../../../../../etc/passwd"}});
  });
  ExpectRefusedAndNothingLeaks(r, "/etc/passwd", "buffer ../../../../../../etc/passwd");
  for (const std::string& uri : {std::string("/etc/passwd"), std::string("file:///etc/passwd")}) {
    const CliResult a = Retarget([&](json& j) { j["buffers"].push_back({{"byteLength", 1}, {"uri", uri}}); });
    ExpectRefusedAndNothingLeaks(a, "/etc/passwd", "buffer " + uri);
  }
}

TEST_F(OutsideFiles, LinksThatLeaveTheFolderAreRefusedTheSameWhetherTheTargetExistsOrNot) {
  // A buffer file that is a link to a file outside, and a folder link to the outside folder.
  fs::create_symlink(Dir("outside/cm.bin"), Dir("a/rig/cm.bin"));
  fs::create_symlink(Dir("outside"), Dir("a/rig/sub"));
  fs::create_symlink("../../outside/cm.bin", Dir("a/rig/relative.bin"));
  for (const std::string& uri : {"cm.bin", "sub/cm.bin", "relative.bin"}) {
    auto edit = [&](json& j) { j["buffers"].push_back({{"byteLength", 4321}, {"uri", uri}}); };
    const CliResult present = Retarget(edit);
    ExpectRefusedAndNothingLeaks(present, Dir("outside/cm.bin"), "link " + uri);
    fs::rename(Dir("outside/cm.bin"), Dir("outside/moved.bin"));
    const CliResult absent = Retarget(edit);
    fs::rename(Dir("outside/moved.bin"), Dir("outside/cm.bin"));
    ExpectRefusedAndNothingLeaks(absent, Dir("outside/cm.bin"), "dangling link " + uri);
    EXPECT_EQ(present.err, absent.err) << "the answer depends on what exists outside";
  }
  // Lexical escapes too: an outside file that exists and one that does not differ only in
  // the uri quoted.
  auto message = [&](const std::string& uri) {
    const CliResult r = Retarget([&](json& j) { j["buffers"].push_back({{"byteLength", 4321}, {"uri", uri}}); });
    std::string err = r.err;
    err.replace(err.find(uri), uri.size(), "URI");
    return err;
  };
  EXPECT_EQ(message("../../outside/cm.bin"), message("../../outside/nothing.bin"));
}

TEST_F(OutsideFiles, LinksInsideTheFolderAndImagesInsideAreKeptButImagesNeverRead) {
  fs::create_directories(Dir("a/rig/real"));
  fs::rename(Dir("a/rig/demo.bin"), Dir("a/rig/real/demo.bin"));
  fs::create_symlink("real/demo.bin", Dir("a/rig/demo.bin"));
  fs::create_directories(Dir("a/rig/tex"));
  const std::string image_bytes = "NOT-A-PNG-" + std::string(300, 'P');
  WriteFile(Dir("a/rig/tex/skin.png"), image_bytes);
  const CliResult r = Retarget([](json& j) { j["images"] = {{{"uri", "tex/skin.png"}}, {{"uri", "tex/missing.png"}}}; });
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::string out = ReadFile(Dir("out/walk.gltf"));
  const json written = json::parse(out);
  ASSERT_EQ(written["images"].size(), 2u);
  EXPECT_EQ(written["images"][0]["uri"], "tex/skin.png");
  EXPECT_EQ(written["images"][1]["uri"], "tex/missing.png");
  EXPECT_EQ(out.find("NOT-A-PNG"), std::string::npos);
}

// --- items 18 and 20: GLB headers --------------------------------------------------------

TEST(GlbHeader, VersionOneIsRefused) {
  TempDir dir;
  const std::string path = dir.File("v1.glb");
  WriteFile(path, MakeGlb(SimpleSkin().dump(), "", 1));
  const CliResult r = RunCli({"info", path});
  ExpectBadInput(r, path, 0, 0, true, "info v1.glb");
  EXPECT_NE(r.err.find("GLB version 1; expected 2"), std::string::npos) << r.err;
  WriteFile(path, MakeGlb(SimpleSkin().dump(), "", 2));
  EXPECT_EQ(RunCli({"info", path}).exit_code, 0);
}

TEST(GlbHeader, AJsonChunkLengthOneShortIsBlamedOnTheJsonChunk) {
  TempDir dir;
  const std::string glb = ReadFile(SharedDataset("gltf/khronos_cesium/RiggedFigure.glb"));
  std::string s = glb;
  const std::uint32_t json_length = ReadU32(s, 12);
  for (int i = 0; i < 4; ++i) s[12 + i] = static_cast<char>(((json_length - 1) >> (8 * i)) & 0xFF);
  const std::string path = dir.File("short.glb");
  WriteFile(path, s);
  const CliResult r = RunCli({"info", path});
  ExpectBadInput(r, path, 0, 0, true, "info short.glb");
  EXPECT_NE(r.err.find(fmt::format("JSON chunk length {} is not a multiple of 4", json_length - 1)), std::string::npos)
      << r.err;
  EXPECT_EQ(r.err.find("BIN"), std::string::npos) << r.err;
}

// --- item 21: size and depth limits, linear time ------------------------------------------

// `chains` chains of `length` nodes, every node a skin joint (no inverse bind matrices:
// the rest is the node TRS).
std::string Chains(int chains, int length) {
  std::string nodes, joints, roots;
  for (int c = 0; c < chains; ++c) {
    for (int k = 0; k < length; ++k) {
      const int n = c * length + k;
      if (n > 0) nodes += ",";
      nodes += "{\"name\":\"j" + std::to_string(n) + "\",\"translation\":[0,0.01,0]";
      if (k + 1 < length) nodes += ",\"children\":[" + std::to_string(n + 1) + "]";
      nodes += "}";
      joints += (n > 0 ? "," : "") + std::to_string(n);
    }
    roots += (c > 0 ? "," : "") + std::to_string(c * length);
  }
  return "{\"asset\":{\"version\":\"2.0\"},\"scenes\":[{\"nodes\":[" + roots + "]}],\"nodes\":[" + nodes +
         "],\"skins\":[{\"joints\":[" + joints + "]}]}";
}

double SecondsOf(const std::function<void()>& fn) {
  const auto start = std::chrono::steady_clock::now();
  fn();
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

TEST(GltfLimits, AHundredThousandNodeChainIsRefusedAtOnce) {
  TempDir dir;
  const std::string path = dir.File("chain.gltf");
  WriteFile(path, Chains(1, 100000));
  CliResult r;
  const double seconds = SecondsOf([&] { r = RunCli({"info", path}); });
  ExpectBadInput(r, path, 0, 0, true, "info chain.gltf");
  EXPECT_NE(r.err.find("100000 entries; expected at most 10000"), std::string::npos) << r.err;
  EXPECT_LT(seconds, 10.0);  // was 23 s; about 0.2 s here
}

TEST(GltfLimits, LevelsBeyond1024AreRefusedAnd1024Load) {
  TempDir dir;
  const std::string path = dir.File("chain.gltf");
  WriteFile(path, Chains(1, kMaxGltfLevels + 1));
  CliResult r = RunCli({"info", path});
  ExpectBadInput(r, path, 0, 0, true, "info chain of 1025");
  EXPECT_NE(r.err.find("1025 levels below its root; expected at most 1024"), std::string::npos) << r.err;
  WriteFile(path, Chains(1, kMaxGltfLevels));
  r = RunCli({"info", path});
  EXPECT_EQ(r.exit_code, 0) << r.err;
}

TEST(GltfLimits, TenThousandJointsAtFullDepthLoadInLinearTime) {
  // 10 chains of 1000: the most the limits allow at nearly the deepest. The loader walked
  // every joint's ancestors once per joint (and once more for the bind space): quadratic.
  TempDir dir;
  const std::string path = dir.File("wide.gltf");
  WriteFile(path, Chains(10, 1000));
  Rig rig;
  Status s;
  RigLoadOptions options;
  options.rest = RestSource::kNode;
  const double seconds = SecondsOf([&] { s = LoadRig(path, options, &rig); });
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_EQ(rig.skeleton.size(), 10000);
  EXPECT_LT(seconds, 5.0);
  for (int i = 1; i < rig.skeleton.size(); ++i) EXPECT_EQ(rig.skeleton.parents[i], i % 1000 == 0 ? kNoParent : i - 1);
}

// --- item 18: a degenerate node transform names the node -----------------------------------

TEST(GltfDegenerate, AZeroScaleUnderRestNodeNamesTheNode) {
  TempDir dir;
  json j = DemoRig();
  int spine = -1;
  for (size_t i = 0; i < j["nodes"].size(); ++i) {
    if (j["nodes"][i].value("name", "") == "spine_02") spine = static_cast<int>(i);
  }
  ASSERT_GE(spine, 0) << "the demo rig has a spine_02 node";
  j["nodes"][spine]["scale"] = {0, 0, 0};
  const std::string path = dir.File("flat.gltf");
  WriteFile(path, j.dump());
  for (const std::vector<std::string>& args :
       std::vector<std::vector<std::string>>{{"info", path, "--rest", "node"},
                                             {"retarget", DemoWalk(), path, "--rest", "node", "-o", dir.File("o.bvh")}}) {
    const CliResult r = RunCli(args);
    ExpectBadInput(r, path, 0, 0, false, args[0]);
    EXPECT_NE(r.err.find(fmt::format("node {} (spine_02): its scale [0, 0, 0] has a zero component", spine)),
              std::string::npos)
        << r.err;
    EXPECT_EQ(r.err.find("try --map"), std::string::npos) << r.err;
  }
  EXPECT_EQ(ListDir(dir.path()), std::vector<std::string>{"flat.gltf"});
}

// --- issue 14: a BIN chunk longer than buffers[0], and .vrm ----------------------------------

// RiggedFigure with its inverse bind matrices copied after the declared end of buffer 0
// (into the BIN chunk's tail) and the skin's accessor pointing there.
std::string FigureWithIbmsInTheChunkTail(int extra_view_bytes, int* ibm_accessor) {
  GlbParts glb = ReadGlb(ReadFile(SharedDataset("gltf/khronos_cesium/RiggedFigure.glb")));
  json& j = glb.gltf;
  const std::uint64_t declared = j["buffers"][0]["byteLength"];
  *ibm_accessor = j["skins"][0]["inverseBindMatrices"];
  const int old_view = j["accessors"][*ibm_accessor]["bufferView"];
  const json view = j["bufferViews"][old_view];
  const std::string ibms = glb.bin.substr(view.value("byteOffset", 0), view["byteLength"].get<size_t>());
  std::string bin = glb.bin.substr(0, declared);
  while (bin.size() % 4 != 0) bin += '\0';
  const size_t at = bin.size();
  bin += ibms;
  j["bufferViews"].push_back({{"buffer", 0}, {"byteOffset", at}, {"byteLength", ibms.size() + extra_view_bytes}});
  j["accessors"][*ibm_accessor]["bufferView"] = j["bufferViews"].size() - 1;
  return MakeGlb(j.dump(), bin);
}

TEST(GlbChunkTail, AccessorDataPastByteLengthButInTheChunkLoadsWithAWarning) {
  TempDir dir;
  int accessor = -1;
  const std::string path = dir.File("tail.glb");
  WriteFile(path, FigureWithIbmsInTheChunkTail(0, &accessor));
  Rig tail, original;
  const Status s = LoadRig(path, RigLoadOptions{}, &tail);
  ASSERT_TRUE(s.ok()) << s.message();
  ASSERT_TRUE(LoadRig(SharedDataset("gltf/khronos_cesium/RiggedFigure.glb"), RigLoadOptions{}, &original).ok());
  bool warned = false;
  for (const std::string& w : tail.warnings) warned = warned || w.find(fmt::format("accessors {} ", accessor)) != std::string::npos;
  EXPECT_TRUE(warned) << "no warning names accessor " << accessor;
  ASSERT_EQ(tail.skeleton.size(), original.skeleton.size());
  const std::vector<Transform> a = RestWorld(tail.skeleton), b = RestWorld(original.skeleton);
  for (int i = 0; i < tail.skeleton.size(); ++i) EXPECT_LT((a[i].translation - b[i].translation).norm(), 1e-9);
  // Through the CLI, with the warning on stderr; the output is a valid file we can load.
  const CliResult r = RunCli({"retarget", DemoWalk(), path, "-o", dir.File("out.glb")});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("inside the GLB's BIN chunk"), std::string::npos) << r.err;
  Rig again;
  EXPECT_TRUE(LoadRig(dir.File("out.glb"), RigLoadOptions{}, &again).ok());
}

TEST(GlbChunkTail, DataPastTheChunkIsStillRefused) {
  TempDir dir;
  int accessor = -1;
  const std::string path = dir.File("past.glb");
  WriteFile(path, FigureWithIbmsInTheChunkTail(4, &accessor));
  const CliResult r = RunCli({"info", path});
  ExpectBadInput(r, path, 0, 0, true, "info past.glb");
  EXPECT_NE(r.err.find("runs past the end of buffers[0]"), std::string::npos) << r.err;
  EXPECT_EQ(ListDir(dir.path()), std::vector<std::string>{"past.glb"});
}

TEST(VrmName, AVrmLoadsExactlyLikeTheSameBytesAsGlb) {
  TempDir dir;
  const std::string bytes = ReadFile(SharedDataset("gltf/khronos_cesium/RiggedFigure.glb"));
  WriteFile(dir.File("figure.glb"), bytes);
  WriteFile(dir.File("figure.VRM"), bytes);
  const CliResult glb = RunCli({"info", dir.File("figure.glb"), "--json"});
  const CliResult vrm = RunCli({"info", dir.File("figure.VRM"), "--json"});
  ASSERT_EQ(vrm.exit_code, 0) << vrm.err;
  EXPECT_EQ(vrm.out, glb.out);
  // And a .vrm holding .gltf text is not a GLB.
  WriteFile(dir.File("text.vrm"), ReadFile(SharedDataset("gltf/synthetic_skins/SimpleSkin_bevy.gltf")));
  const CliResult text = RunCli({"info", dir.File("text.vrm")});
  ExpectBadInput(text, dir.File("text.vrm"), 0, 0, true, "info text.vrm");
  EXPECT_NE(text.err.find("GLB magic"), std::string::npos) << text.err;
}

}  // namespace
}  // namespace bvhfit::testing
