// The bad cfg and bad glTF corpora, generated from valid files: an identity cfg for a
// real BVH (cut at every separator, non-finite angles, out-of-range and duplicate
// indices, a million lines) through `bvhfit apply`, and real glTF/GLB rigs with broken
// node indices, node cycles and truncated buffers through `bvhfit info`. Every case must
// meet the contract in tests/badinput_util.h and leave no output file.
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "tests/badinput_util.h"
#include "tests/test_util.h"

namespace bvhfit::testing {
namespace {

using nlohmann::json;

constexpr int kExample1Joints = 18;  // ROOT/JOINT lines in biovision_classic/example1.bvh

std::string IdentityLine(int source, int target) {
  return std::to_string(source) + ";" + std::to_string(target) + ";(0,0,0);(0,0,0);(0,0,0);(0,0,0);";
}

// One line per joint, mapping each joint of example1 onto itself.
std::vector<std::string> IdentityCfgLines() {
  std::vector<std::string> lines = {"# identity cfg for example1.bvh onto itself"};
  for (int j = 0; j < kExample1Joints; ++j) lines.push_back(IdentityLine(j, j));
  return lines;
}

std::string Join(const std::vector<std::string>& lines) {
  std::string s;
  for (const std::string& l : lines) s += l + "\n";
  return s;
}

struct BadCfg {
  std::string name;
  std::string contents;
  int line;  // the cfg line the message must name
};

std::vector<BadCfg> CfgCases() {
  std::vector<BadCfg> cases;
  const std::vector<std::string> good = IdentityCfgLines();
  // Line 3 (joint 1) cut at and after every separator. The cut that only drops the final
  // ';' is a valid lenient line (cfg-format.md), so it is not in the corpus.
  const std::string full = good[2];
  for (size_t i = 0; i < full.size(); ++i) {
    if (std::strchr(";(,)", full[i]) == nullptr) continue;
    for (size_t cut : {i, i + 1}) {
      if (cut == 0 || cut >= full.size() - 1) continue;
      std::vector<std::string> lines = good;
      lines[2] = full.substr(0, cut);
      cases.push_back({"cut_" + std::to_string(cut) + ".cfg", Join(lines), 3});
    }
  }
  const std::vector<std::string> numbers = {"nan", "inf", "-inf", "1e999", "0x10", "", "1,2"};
  for (size_t slot = 0; slot < 4; ++slot) {
    for (size_t k = 0; k < numbers.size(); ++k) {
      std::vector<std::string> lines = good;
      std::string triples[4] = {"(0,0,0)", "(0,0,0)", "(0,0,0)", "(0,0,0)"};
      triples[slot] = "(" + numbers[k] + ",0,0)";
      lines[4] = "3;3;" + triples[0] + ";" + triples[1] + ";" + triples[2] + ";" + triples[3] + ";";
      cases.push_back({"angle_" + std::to_string(slot) + "_" + std::to_string(k) + ".cfg", Join(lines), 5});
    }
  }
  // Indices: out of range (the BVH has 18 joints, the rig 18 nodes), negative, overflowing,
  // not numbers, and a target driven twice.
  const std::vector<std::pair<std::string, std::string>> indices = {
      {"18", "0"}, {"0", "18"}, {"-1", "0"}, {"0", "-1"}, {"99999999999", "0"}, {"0", "4294967296"},
      {"Hips", "0"}, {"1.5", "0"}, {"", "0"}, {"0", ""}};
  for (size_t k = 0; k < indices.size(); ++k) {
    std::vector<std::string> lines = good;
    lines[6] = indices[k].first + ";" + indices[k].second + ";(0,0,0);(0,0,0);(0,0,0);(0,0,0);";
    cases.push_back({"index_" + std::to_string(k) + ".cfg", Join(lines), 7});
  }
  {
    std::vector<std::string> lines = good;
    lines[8] = IdentityLine(7, 2);  // node 2 is already driven by line 4
    cases.push_back({"duplicate_target.cfg", Join(lines), 9});
  }
  {
    std::vector<std::string> lines = good;
    lines[5] = std::string("4;4;(0,0,0)") + '\0' + ";(0,0,0);(0,0,0);(0,0,0);";
    cases.push_back({"nul_in_line.cfg", Join(lines), 6});
  }
  // A million lines. Syntactically fine but every one drives node 0: the error is the
  // second line that does (line 3). Then the same with a broken last line, which the
  // reader meets first: the message must count all the way to 1,000,000.
  {
    std::string text = "# a million lines\n";
    text.reserve(40u * 1000000u);
    for (int i = 2; i <= 1000000; ++i) text += IdentityLine(0, 0) + "\n";
    cases.push_back({"million_duplicates.cfg", text, 3});
    text.resize(text.size() - IdentityLine(0, 0).size() - 1);
    text += "0;0;(0,0\n";
    cases.push_back({"million_last_broken.cfg", text, 1000000});
  }
  return cases;
}

TEST(BadCfgCorpus, TheIdentityCfgItselfApplies) {
  TempDir dir;
  const std::string bvh = dir.File("walk.bvh"), cfg = dir.File("walk.cfg"), out = dir.File("out.bvh");
  WriteFile(bvh, ReadFile(SharedDataset("bvh/biovision_classic/example1.bvh")));
  WriteFile(cfg, Join(IdentityCfgLines()));
  const CliResult r = RunCli({"apply", bvh, bvh, "--cfg", cfg, "-o", out});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(FileExists(out));
}

TEST(BadCfgCorpus, EveryCaseFailsThroughApplyWithTheLineAndNoOutput) {
  const std::string bvh_text = ReadFile(SharedDataset("bvh/biovision_classic/example1.bvh"));
  ASSERT_FALSE(bvh_text.empty());
  const std::vector<BadCfg> cases = CfgCases();
  EXPECT_GT(cases.size(), 60u);
  for (const BadCfg& c : cases) {
    TempDir dir;
    const std::string bvh = dir.File("walk.bvh"), cfg = dir.File(c.name);
    WriteFile(bvh, bvh_text);
    WriteFile(cfg, c.contents);
    KeepForMeasurement(cfg, {"apply", SharedDataset("bvh/biovision_classic/example1.bvh"),
                             SharedDataset("bvh/biovision_classic/example1.bvh"), "--cfg", "{}", "-o",
                             "/tmp/bvhfit_badinput_never_written.bvh"});
    ExpectBadInput(RunCli({"apply", bvh, bvh, "--cfg", cfg, "-o", dir.File("out.bvh")}), cfg, c.line, c.line, false,
                   "apply --cfg " + c.name);
    EXPECT_EQ(ListDir(dir.path()), (std::vector<std::string>{c.name, "walk.bvh"})) << c.name;
  }
}

TEST(BadCfgCorpus, BinaryFileAsCfg) {
  TempDir dir;
  const std::string bvh = dir.File("walk.bvh"), cfg = dir.File("fox.cfg");
  WriteFile(bvh, ReadFile(SharedDataset("bvh/biovision_classic/example1.bvh")));
  WriteFile(cfg, ReadFile(SharedDataset("gltf/fox_bevy/Fox.glb")));
  // The first line is a comment whatever it holds; the first fault is at line 2 or later.
  ExpectBadInput(RunCli({"apply", bvh, bvh, "--cfg", cfg, "-o", dir.File("out.bvh")}), cfg, 2, 1 << 30, false,
                 "apply --cfg fox.cfg");
  EXPECT_EQ(ListDir(dir.path()), (std::vector<std::string>{"fox.cfg", "walk.bvh"}));
}

struct BadRig {
  std::string name;
  std::string contents;
};

// SimpleSkin (3 nodes: a mesh node, joints 1 and 2) with one field broken per case.
std::vector<BadRig> GltfCases() {
  std::vector<BadRig> cases;
  const json base = json::parse(ReadFile(SharedDataset("gltf/synthetic_skins/SimpleSkin_bevy.gltf")));
  auto add = [&](const std::string& name, auto edit) {
    json j = base;
    edit(j);
    cases.push_back({name + ".gltf", j.dump()});
  };
  add("skin_joint_99", [](json& j) { j["skins"][0]["joints"][1] = 99; });
  add("skin_joint_3", [](json& j) { j["skins"][0]["joints"][1] = 3; });  // one past the end
  add("skin_joint_negative", [](json& j) { j["skins"][0]["joints"][0] = -1; });
  // tinygltf 2.7 narrows 2^40 to int 0 (node 0) without a word: our JSON pre-check refuses it.
  add("skin_joint_2pow40", [](json& j) { j["skins"][0]["joints"][0] = 1099511627776LL; });
  add("skin_joint_fraction", [](json& j) { j["skins"][0]["joints"][0] = 1.5; });
  add("skin_joint_string", [](json& j) { j["skins"][0]["joints"][0] = "Hips"; });
  add("skin_skeleton_99", [](json& j) { j["skins"][0]["skeleton"] = 99; });
  add("skin_no_joints", [](json& j) { j["skins"][0]["joints"] = json::array(); });
  add("node_child_99", [](json& j) { j["nodes"][1]["children"] = {99}; });
  add("node_cycle", [](json& j) { j["nodes"][2]["children"] = {1}; });        // 1 -> 2 -> 1
  add("node_own_child", [](json& j) { j["nodes"][2]["children"] = {2}; });
  add("node_two_parents", [](json& j) { j["nodes"][0]["children"] = {1, 2}; });  // 2 under 0 and 1
  add("scene_node_99", [](json& j) { j["scenes"][0]["nodes"] = {99}; });
  add("ibm_accessor_99", [](json& j) { j["skins"][0]["inverseBindMatrices"] = 99; });
  add("ibm_too_few", [](json& j) { j["accessors"][4]["count"] = 1; });
  add("ibm_not_mat4", [](json& j) { j["accessors"][4]["type"] = "VEC3"; });
  add("ibm_offset_past_end", [](json& j) { j["accessors"][4]["byteOffset"] = 1 << 20; });
  add("ibm_count_huge", [](json& j) { j["accessors"][4]["count"] = 4000000000LL; });
  // byteOffset + the bound check wrap around 2^64: the check passed and the reader read
  // 64 bytes before the buffer (found here; tests/fuzz_regressions/rig/).
  add("ibm_offset_wraps", [](json& j) { j["accessors"][4]["byteOffset"] = 18446744073709551552ULL; });
  add("view_longer_than_buffer", [](json& j) { j["bufferViews"][3]["byteLength"] = 1 << 20; });
  add("buffer_longer_than_data", [](json& j) { j["buffers"][2]["byteLength"] = 4096; });
  add("buffer_base64_cut", [](json& j) {
    std::string uri = j["buffers"][2]["uri"];
    j["buffers"][2]["uri"] = uri.substr(0, uri.size() / 2);
  });
  add("buffer_missing_file", [](json& j) { j["buffers"][2]["uri"] = "no_such_file.bin"; });
  // tinygltf 2.7 drops a rotation array holding a string and loads identity: refused.
  add("rotation_string", [](json& j) { j["nodes"][1]["rotation"] = {0, 0, "nan", 1}; });
  add("rotation_three", [](json& j) { j["nodes"][1]["rotation"] = {0, 0, 1}; });
  add("children_string", [](json& j) { j["nodes"][1]["children"] = {"2"}; });
  // Numbers JSON can spell but a double cannot hold: nlohmann and tinygltf read them as
  // infinity, which would put inf/NaN into every rest transform below the node.
  for (const char* field : {"translation", "rotation"}) {
    json j = base;
    j["nodes"][1][field] = field == std::string("rotation") ? json{0, 0, 0.25, 12345.5} : json{12345.5, 0, 0};
    std::string text = j.dump();
    text.replace(text.find("12345.5"), 7, "1e999");
    cases.push_back({std::string(field) + "_1e999.gltf", text});
  }
  {  // Inverse bind matrices made of NaN floats (all bits set), same byte length.
    json j = base;
    j["buffers"][2]["uri"] = "data:application/gltf-buffer;base64," + std::string(170, '/') + "8=";
    cases.push_back({"ibm_nan.gltf", j.dump()});
  }
  {
    const std::string text = base.dump();
    cases.push_back({"json_cut.gltf", text.substr(0, text.size() / 2)});
  }
  cases.push_back({"empty.gltf", ""});
  return cases;
}

void PutU32(std::string* s, size_t at, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) (*s)[at + i] = static_cast<char>((v >> (8 * i)) & 0xFF);
}

// RiggedFigure.glb: 12-byte header, JSON chunk, BIN chunk; cut and lied about.
std::vector<BadRig> GlbCases() {
  std::vector<BadRig> cases;
  const std::string glb = ReadFile(SharedDataset("gltf/khronos_cesium/RiggedFigure.glb"));
  std::uint32_t json_length = 0;
  std::memcpy(&json_length, glb.data() + 12, 4);  // little-endian host assumed (x86-64)
  const size_t bin_header = 20 + size_t{json_length};
  for (size_t cut : {size_t{6}, size_t{12}, size_t{20}, size_t{20} + json_length / 2, bin_header, bin_header + 8,
                     bin_header + 8 + (glb.size() - bin_header - 8) / 2, glb.size() - 1}) {
    cases.push_back({"cut_" + std::to_string(cut) + ".glb", glb.substr(0, cut)});
  }
  {  // Header and chunk lengths that lie. The cut-in-the-middle file with a header length that
     // still matches the bytes present: only the BIN chunk knows it is short.
    std::string s = glb;
    PutU32(&s, 8, 0xFFFFFFFFu);
    cases.push_back({"header_length_huge.glb", s});
    s = glb;
    PutU32(&s, 12, 0xFFFFFFF0u);
    cases.push_back({"json_length_huge.glb", s});
    s = glb;
    PutU32(&s, bin_header, 0xFFFFFFF0u);
    cases.push_back({"bin_length_huge.glb", s});
    s = glb.substr(0, bin_header + 8 + 1000);
    PutU32(&s, 8, static_cast<std::uint32_t>(s.size()));
    PutU32(&s, bin_header, 1000);
    cases.push_back({"bin_shorter_than_buffer.glb", s});
  }
  cases.push_back({"bvh_renamed.glb", ReadFile(SharedDataset("bvh/biovision_classic/example1.bvh"))});
  return cases;
}

TEST(BadRigCorpus, TheBaseFilesLoad) {
  for (const char* rel : {"gltf/synthetic_skins/SimpleSkin_bevy.gltf", "gltf/khronos_cesium/RiggedFigure.glb"}) {
    const CliResult r = RunCli({"info", SharedDataset(rel)});
    EXPECT_EQ(r.exit_code, 0) << rel << ": " << r.err;
  }
}

TEST(BadRigCorpus, EveryCaseFailsThroughInfoWithNoOutput) {
  std::vector<BadRig> cases = GltfCases();
  for (BadRig& c : GlbCases()) cases.push_back(std::move(c));
  for (const BadRig& c : cases) {
    TempDir dir;
    const std::string path = dir.File(c.name);
    WriteFile(path, c.contents);
    KeepForMeasurement(path, {"info", "{}"});
    ExpectBadInput(RunCli({"info", path}), path, 0, 0, true, "info " + c.name);
    ExpectBadInput(RunCli({"info", path, "--json"}), path, 0, 0, true, "info --json " + c.name);
    EXPECT_EQ(ListDir(dir.path()), std::vector<std::string>{c.name});
  }
}

TEST(BadRigCorpus, BrokenRigAsApplyTargetWritesNothing) {
  // The rig that fails to load must stop `apply` before any output exists.
  TempDir dir;
  const std::string bvh = dir.File("walk.bvh"), cfg = dir.File("walk.cfg"), rig = dir.File("cycle.gltf");
  WriteFile(bvh, ReadFile(SharedDataset("bvh/biovision_classic/example1.bvh")));
  WriteFile(cfg, "# empty mapping\n");
  json j = json::parse(ReadFile(SharedDataset("gltf/synthetic_skins/SimpleSkin_bevy.gltf")));
  j["nodes"][2]["children"] = {1};
  WriteFile(rig, j.dump());
  for (const std::string out : {"out.gltf", "out.bvh"}) {
    ExpectBadInput(RunCli({"apply", bvh, rig, "--cfg", cfg, "-o", dir.File(out)}), rig, 0, 0, false, "apply " + out);
  }
  EXPECT_EQ(ListDir(dir.path()), (std::vector<std::string>{"cycle.gltf", "walk.bvh", "walk.cfg"}));
}

TEST(BadRigCorpus, ExternalBufferOutsideTheRigFolderIsRefused) {
  // A glTF from the internet must not make bvhfit read (and, through `apply -o out.glb`,
  // embed and pass on) any other file on the machine: external buffer URIs may only name
  // files in the glTF's own folder. The outside file holds valid inverse bind matrices
  // (two identities), so only that rule can stop the load.
  TempDir outside, rig_dir;
  std::string identities;
  for (int m = 0; m < 2; ++m) {
    for (int i = 0; i < 16; ++i) {
      const float v = (i % 5 == 0) ? 1.0f : 0.0f;
      identities.append(reinterpret_cast<const char*>(&v), sizeof v);
    }
  }
  WriteFile(outside.File("ibm.bin"), identities);
  const std::string relative = "../" + std::filesystem::path(outside.path()).filename().string() + "/ibm.bin";
  for (const std::string& uri : {outside.File("ibm.bin"), relative, "file://" + outside.File("ibm.bin")}) {
    SCOPED_TRACE(uri);
    json j = json::parse(ReadFile(SharedDataset("gltf/synthetic_skins/SimpleSkin_bevy.gltf")));
    j["buffers"][2]["uri"] = uri;
    const std::string path = rig_dir.File("outside.gltf");
    WriteFile(path, j.dump());
    ExpectBadInput(RunCli({"info", path}), path, 0, 0, true, "info with buffer uri " + uri);
  }
  // The same buffer beside the glTF loads: the rule refuses only the escape.
  json j = json::parse(ReadFile(SharedDataset("gltf/synthetic_skins/SimpleSkin_bevy.gltf")));
  j["buffers"][2]["uri"] = "ibm.bin";
  WriteFile(rig_dir.File("ibm.bin"), identities);
  WriteFile(rig_dir.File("beside.gltf"), j.dump());
  const CliResult r = RunCli({"info", rig_dir.File("beside.gltf")});
  EXPECT_EQ(r.exit_code, 0) << r.err;
}

TEST(BadFilesCorpus, PeakMemoryOfEveryCaseUnderBound) {
  if (SanitizerBuild()) GTEST_SKIP() << "sanitizer allocators inflate RSS";
  EXPECT_LT(MaxChildRssMiB(), kBadInputRssBoundMiB);
}

}  // namespace
}  // namespace bvhfit::testing
