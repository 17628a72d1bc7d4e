// `bvhfit batch` end to end on copies of real clips (cropped short), plus a corrupt file and
// one that cannot be opened: good clips come out and load, bad ones are reported, inputs
// are untouched, --resume does no work, and two shards merge into the whole.
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <map>
#include <set>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <tiny_gltf.h>

#include "src/bvh.h"
#include "src/rig.h"
#include "src/rig_measure.h"
#include "tests/bvh_clip.h"
#include "tests/test_util.h"
#include "tools/app/batch.h"

namespace bvhfit {
namespace {
namespace fs = std::filesystem;
using json = nlohmann::json;
using ::bvhfit::testing::ReadFile;
using ::bvhfit::testing::RunCli;
using ::bvhfit::testing::SharedDataset;
using ::bvhfit::testing::TempDir;
using ::bvhfit::testing::WriteFile;

constexpr std::int64_t kMaxFrames = 24;  // keeps the test quick; the library crops

// Copies a real clip into `to`, keeping at most kMaxFrames frames (the hierarchy as read).
void CopyClip(const std::string& from, const std::string& to) {
  RawBvh bvh;
  ASSERT_TRUE(ReadBvhFile(from, BvhReadOptions{}, &bvh).ok()) << from;
  testing::KeepFirstFrames(kMaxFrames, &bvh);
  testing::WriteBvhClip(bvh, to, /*decimals=*/-1);  // exact
}

// Every file below `root` (symlinks as links) with a content hash: what "unchanged" means.
std::map<std::string, std::string> Snapshot(const std::string& root) {
  std::map<std::string, std::string> out;
  for (const auto& e : fs::recursive_directory_iterator(root)) {
    const std::string rel = fs::relative(e.path(), root).generic_string();
    if (fs::is_symlink(e.symlink_status())) {
      out[rel] = "link:" + fs::read_symlink(e.path()).string();
    } else if (e.is_regular_file()) {
      out[rel] = std::to_string(app::StableHash64(ReadFile(e.path().string())));
    }
  }
  return out;
}

std::int64_t MtimeNs(const std::string& path) {
  struct stat st;
  if (::stat(path.c_str(), &st) != 0) return -1;
  return static_cast<std::int64_t>(st.st_mtim.tv_sec) * 1000000000 + st.st_mtim.tv_nsec;
}

json ReadJson(const std::string& path) {
  json j = json::parse(ReadFile(path), nullptr, false);
  EXPECT_FALSE(j.is_discarded()) << path;
  return j;
}

class BatchTest : public ::testing::Test {
 protected:
  void SetUp() override {
    in_ = dir_.File("in");
    // Five conventions (CMU MotionBuilder, CMU Daz, Biovision, Bandai, MHX with dummies).
    CopyClip(SharedDataset("bvh/assimp_cmu/01_01.bvh"), in_ + "/cmu/01_01.bvh");
    CopyClip(SharedDataset("bvh/makehuman_cmu/12_03_cmu_mb.bvh"), in_ + "/cmu/12_03.bvh");  // same skeleton family
    CopyClip(SharedDataset("bvh/makehuman_cmu/02_02_cmu_daz.bvh"), in_ + "/daz/02_02.bvh");
    CopyClip(SharedDataset("bvh/biovision_classic/example1.bvh"), in_ + "/classic/example1.bvh");
    CopyClip(SharedDataset("bvh/bandai_namco/dataset-1_dash_normal_001.bvh"), in_ + "/bandai/dash.bvh");
    CopyClip(SharedDataset("bvh/makehuman_rigs/walk1_mhx_dummy.bvh"), in_ + "/mhx/walk1.bvh");
    good_ = {"bandai/dash.bvh", "classic/example1.bvh", "cmu/01_01.bvh", "cmu/12_03.bvh", "daz/02_02.bvh", "mhx/walk1.bvh"};
    // Corrupt: the hierarchy cut in the middle.
    fs::create_directories(in_ + "/bad");
    const std::string text = ReadFile(SharedDataset("bvh/biovision_classic/example1.bvh"));
    WriteFile(in_ + "/bad/corrupt.bvh", text.substr(0, text.size() / 5));
    // Unreadable: tests run as root, and root reads a chmod 000 file anyway, so a mode
    // change proves nothing. A dangling symlink fails open() for every user (ENOENT).
    ASSERT_EQ(::symlink((in_ + "/bad/gone.bvh").c_str(), (in_ + "/bad/unreadable.bvh").c_str()), 0);
    bad_ = {"bad/corrupt.bvh", "bad/unreadable.bvh"};
    target_ = SharedDataset("gltf/quaternius_cc0/RobotExpressive_robot.glb");
    ASSERT_TRUE(LoadRig(target_, RigLoadOptions{}, &robot_).ok());
    tinygltf::Model model;
    tinygltf::TinyGLTF loader;
    std::string err, warn;
    ASSERT_TRUE(loader.LoadBinaryFromFile(&model, &err, &warn, target_)) << err;
    robot_animations_ = model.animations.size();
  }

  std::map<std::string, json> ClipsByInput(const json& report) {
    std::map<std::string, json> out;
    for (const json& c : report["clips"]) out[c["input"].get<std::string>()] = c;
    return out;
  }

  TempDir dir_;
  std::string in_, target_;
  Rig robot_;
  size_t robot_animations_ = 0;
  std::vector<std::string> good_, bad_;
};

TEST_F(BatchTest, RetargetsGoodClipsReportsBadOnesAndResumes) {
  const auto before = Snapshot(in_);
  const std::string out = dir_.File("out");
  const auto run = RunCli({"batch", in_, "--target", target_, "-o", out, "--jobs", "2"});
  EXPECT_EQ(run.exit_code, 1) << run.out << run.err;  // some clips failed
  // Not a terminal: plain progress lines, one per clip.
  EXPECT_NE(run.err.find("batch: [8/8]"), std::string::npos) << run.err;
  EXPECT_NE(run.out.find("FAILED bad/corrupt.bvh"), std::string::npos) << run.out;

  const json report = ReadJson(out + "/report.json");
  auto clips = ClipsByInput(report);
  ASSERT_EQ(clips.size(), good_.size() + bad_.size()) << report.dump(1);
  std::set<std::string> cfgs;
  for (const std::string& rel : good_) {
    const json& c = clips[rel];
    EXPECT_EQ(c["status"], "ok") << c.dump();
    EXPECT_EQ(c["error"], "");
    const std::string output = out + "/" + c["output"].get<std::string>();
    EXPECT_EQ(c["output"].get<std::string>(), fs::path(rel).replace_extension(".glb").generic_string());
    Rig loaded;
    ASSERT_TRUE(LoadRig(output, RigLoadOptions{}, &loaded).ok()) << output;
    EXPECT_EQ(loaded.skeleton.names, robot_.skeleton.names);
    // The rig file itself, with one more animation: the clip's.
    tinygltf::Model model;
    tinygltf::TinyGLTF loader;
    std::string err, warn;
    ASSERT_TRUE(loader.LoadBinaryFromFile(&model, &err, &warn, output)) << err;
    EXPECT_EQ(model.animations.size(), robot_animations_ + 1);
    RawBvh clip;
    ASSERT_TRUE(ReadBvhFile(in_ + "/" + rel, BvhReadOptions{}, &clip).ok());
    EXPECT_EQ(c["frames"].get<std::int64_t>(), clip.num_frames);
    EXPECT_GT(c["bones"].get<int>(), 0);
    EXPECT_EQ(c["cfg_source"], "solved");
    // One solved cfg per distinct skeleton, written beside the outputs.
    EXPECT_TRUE(fs::exists(out + "/" + c["cfg"].get<std::string>())) << c.dump();
    cfgs.insert(c["cfg"].get<std::string>());
  }
  // 01_01 and 12_03 differ (LFingers vs LeftHandIndex1), so six clips, six skeletons; the
  // key itself is tested in batch_driver_test.
  EXPECT_EQ(cfgs.size(), 6u);
  for (const std::string& rel : bad_) {
    const json& c = clips[rel];
    EXPECT_EQ(c["status"], "failed") << c.dump();
    EXPECT_NE(c["error"].get<std::string>().find(fs::path(rel).filename().string()), std::string::npos) << c.dump();
    EXPECT_FALSE(fs::exists(out + "/" + c["output"].get<std::string>()));
  }
  // Inputs untouched, and no temporary file left anywhere.
  EXPECT_EQ(Snapshot(in_), before);
  for (const auto& e : fs::recursive_directory_iterator(out)) {
    EXPECT_EQ(e.path().filename().string().find(".tmp"), std::string::npos) << e.path();
  }

  // --resume: every good clip is skipped and its output left as it was; bad ones are retried.
  std::map<std::string, std::int64_t> mtimes;
  for (const auto& e : fs::recursive_directory_iterator(out)) {
    if (e.is_regular_file() && e.path().filename() != "report.json") mtimes[e.path().string()] = MtimeNs(e.path().string());
  }
  const auto again = RunCli({"batch", in_, "--target", target_, "-o", out, "--jobs", "2", "--resume"});
  EXPECT_EQ(again.exit_code, 1) << again.out << again.err;
  clips = ClipsByInput(ReadJson(out + "/report.json"));
  for (const std::string& rel : good_) EXPECT_EQ(clips[rel]["status"], "skipped") << clips[rel].dump();
  for (const std::string& rel : bad_) EXPECT_EQ(clips[rel]["status"], "failed") << clips[rel].dump();
  for (const auto& [path, mtime] : mtimes) EXPECT_EQ(MtimeNs(path), mtime) << path << " was rewritten";
  EXPECT_EQ(Snapshot(in_), before);

  // A changed input is redone on resume.
  CopyClip(SharedDataset("bvh/biovision_classic/debug.bvh"), in_ + "/classic/example1.bvh");
  const auto changed = RunCli({"batch", in_, "--target", target_, "-o", out, "--jobs", "2", "--resume"});
  clips = ClipsByInput(ReadJson(out + "/report.json"));
  EXPECT_EQ(clips["classic/example1.bvh"]["status"], "ok") << changed.err;
  EXPECT_EQ(clips["cmu/01_01.bvh"]["status"], "skipped");
}

TEST_F(BatchTest, ShardsMergeIntoTheWholeAndCfgBesideAClipWins) {
  // A default.cfg in one folder: used for every clip there (Torque's lookup), here one
  // line (hips -> Body) so its use is visible in the report.
  const int body = robot_.skeleton.Find("Body");
  ASSERT_GE(body, 0);
  WriteFile(in_ + "/classic/default.cfg", "# hand\n0;" + std::to_string(body) + ";(0,0,0);(0,0,0);(0,0,0);(0,0,0);\n");
  // A bad <motion>.cfg beside one clip: that clip fails, naming the cfg's line.
  WriteFile(in_ + "/mhx/walk1.cfg", "# hand\n0;9999;(0,0,0);(0,0,0);(0,0,0);(0,0,0);\n");

  const std::string out = dir_.File("sharded");
  std::set<std::string> seen;
  for (int shard = 0; shard < 2; ++shard) {
    const auto r = RunCli({"batch", in_, "--target", target_, "-o", out, "--jobs", "2", "--format", "bvh", "--shard",
                           std::to_string(shard) + "/2"});
    EXPECT_NE(r.exit_code, 2) << r.err;
    const json part = ReadJson(out + "/report.shard-" + std::to_string(shard) + "-of-2.json");
    for (const json& c : part["clips"]) {
      const std::string rel = c["input"].get<std::string>();
      EXPECT_TRUE(seen.insert(rel).second) << rel << " in two shards";
      EXPECT_TRUE(app::InShard(rel, app::Shard{shard, 2})) << rel;
    }
  }
  const auto merge = RunCli({"batch", "--merge-reports", out + "/report.shard-0-of-2.json",
                             out + "/report.shard-1-of-2.json", "-o", out + "/report.json"});
  EXPECT_EQ(merge.exit_code, 1) << merge.out << merge.err;  // the bad clips are in it
  const json merged = ReadJson(out + "/report.json");
  auto clips = ClipsByInput(merged);
  EXPECT_EQ(clips.size(), good_.size() + bad_.size());
  EXPECT_EQ(seen.size(), good_.size() + bad_.size());

  EXPECT_EQ(clips["classic/example1.bvh"]["status"], "ok");
  EXPECT_EQ(clips["classic/example1.bvh"]["cfg_source"], "default");
  EXPECT_EQ(clips["classic/example1.bvh"]["bones"], 1);
  EXPECT_EQ(clips["mhx/walk1.bvh"]["status"], "failed");
  EXPECT_NE(clips["mhx/walk1.bvh"]["error"].get<std::string>().find("walk1.cfg"), std::string::npos)
      << clips["mhx/walk1.bvh"].dump();
  for (const std::string& rel : good_) {
    if (rel == "mhx/walk1.bvh") continue;
    const json& c = clips[rel];
    ASSERT_EQ(c["status"], "ok") << c.dump();
    RawBvh output;
    EXPECT_TRUE(ReadBvhFile(out + "/" + c["output"].get<std::string>(), BvhReadOptions{}, &output).ok());
    EXPECT_EQ(output.num_frames, c["frames"].get<std::int64_t>());
    // Containers above the hips are folded into the BVH root (tools/app/output.h).
    int containers = 0;
    for (int a = robot_.skeleton.parents[FindPelvis(robot_.skeleton)]; a != kNoParent; a = robot_.skeleton.parents[a]) {
      ++containers;
    }
    EXPECT_EQ(output.num_joints(), robot_.skeleton.size() - containers);
  }
}

TEST(BatchCli, SetupErrorsAreExit2) {
  TempDir dir;
  const std::string target = SharedDataset("gltf/quaternius_cc0/RobotExpressive_robot.glb");
  const std::string clip = SharedDataset("bvh/biovision_classic/example1.bvh");
  EXPECT_EQ(RunCli({"batch", dir.File("nothing"), "--target", target, "-o", dir.File("o")}).exit_code, 2);
  EXPECT_EQ(RunCli({"batch", clip, "--target", dir.File("missing.glb"), "-o", dir.File("o")}).exit_code, 2);
  EXPECT_EQ(RunCli({"batch", clip, "--target", target, "-o", dir.File("o"), "--shard", "2/2"}).exit_code, 2);
  EXPECT_EQ(RunCli({"batch", clip, "--target", target, "-o", dir.File("o"), "--format", "fbx"}).exit_code, 2);
  // glb output rewrites a glTF rig: a BVH rig cannot give one.
  EXPECT_EQ(RunCli({"batch", clip, "--target", clip, "-o", dir.File("o"), "--format", "glb"}).exit_code, 2);
  // The output folder inside the input folder would feed outputs back as inputs.
  fs::create_directories(dir.File("lib"));
  CopyClip(clip, dir.File("lib/a.bvh"));
  EXPECT_EQ(RunCli({"batch", dir.File("lib"), "--target", target, "-o", dir.File("lib/out")}).exit_code, 2);
  EXPECT_FALSE(fs::exists(dir.File("o")));
}

}  // namespace
}  // namespace bvhfit
