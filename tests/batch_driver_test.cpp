// The generic parts of `bvhfit batch`: discovery, sharding, the pool, reports and merging.
// No retargeting here (batch_cli_test.cpp runs the real thing on real files).
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <filesystem>
#include <mutex>
#include <set>
#include <stdexcept>

#include <gtest/gtest.h>

#include "tests/test_util.h"
#include "tools/app/batch.h"

namespace bvhfit::app {
namespace {
namespace fs = std::filesystem;
using ::bvhfit::testing::TempDir;
using ::bvhfit::testing::WriteFile;

TEST(StableHash64, IsFnv1a64) {
  // Published FNV-1a 64-bit test vectors (Noll's reference list).
  EXPECT_EQ(StableHash64(""), 0xcbf29ce484222325ull);
  EXPECT_EQ(StableHash64("a"), 0xaf63dc4c8601ec8cull);
  EXPECT_EQ(StableHash64("foobar"), 0x85944171f73967e8ull);
}

TEST(ContentHashHex, IsXxh3_64AsXxhsumPrintsIt) {
  // `xxhsum -H3` (xxHash 0.8.1) of the same bytes; 100 and 1000 bytes take XXH3's
  // medium and long paths.
  EXPECT_EQ(ContentHashHex(""), "2d06800538d394c2");
  EXPECT_EQ(ContentHashHex("a"), "e6c632b61e964e1f");
  EXPECT_EQ(ContentHashHex("foobar"), "d78fda63144c5c84");
  EXPECT_EQ(ContentHashHex(std::string(100, 'x')), "c90984ffdf50ce42");
  EXPECT_EQ(ContentHashHex(std::string(1000, 'x')), "c0a4877b962cba82");
}

TEST(ParseShard, AcceptsIOfNAndRejectsTheRest) {
  Shard s;
  ASSERT_TRUE(ParseShard("0/1", &s).ok());
  EXPECT_EQ(s.index, 0);
  EXPECT_EQ(s.count, 1);
  ASSERT_TRUE(ParseShard("3/4", &s).ok());
  EXPECT_EQ(s.index, 3);
  EXPECT_EQ(s.count, 4);
  for (const char* bad : {"4/4", "-1/4", "1/0", "1", "1/2x", "a/b", "", "1/2/3"}) {
    EXPECT_FALSE(ParseShard(bad, &s).ok()) << bad;
  }
}

TEST(InShard, EveryClipInExactlyOneShardAndStableWhenTheListChanges) {
  std::vector<std::string> names;
  for (int i = 0; i < 500; ++i) names.push_back("subject_" + std::to_string(i / 20) + "/clip_" + std::to_string(i) + ".bvh");
  for (int n : {1, 2, 3, 7}) {
    std::vector<int> per_shard(static_cast<size_t>(n), 0);
    for (const std::string& name : names) {
      int owners = 0;
      for (int i = 0; i < n; ++i) {
        if (InShard(name, Shard{i, n})) {
          ++owners;
          ++per_shard[static_cast<size_t>(i)];
        }
      }
      EXPECT_EQ(owners, 1) << name << " in " << n << " shards";
    }
    // A hash spreads 500 names about evenly: no shard gets less than half its share.
    for (int count : per_shard) EXPECT_GT(count, 500 / n / 2) << n;
  }
  // The shard of a clip depends on its own name only.
  EXPECT_EQ(InShard("a/b.bvh", Shard{1, 3}), InShard("a/b.bvh", Shard{1, 3}));
}

TEST(DiscoverInputs, WalksFoldersSortedWithRelativePaths) {
  TempDir dir;
  fs::create_directories(dir.File("lib/b_subject"));
  fs::create_directories(dir.File("lib/a_subject"));
  fs::create_directories(dir.File("lib/.hidden"));
  WriteFile(dir.File("lib/b_subject/02.bvh"), "x");
  WriteFile(dir.File("lib/b_subject/01.BVH"), "x");
  WriteFile(dir.File("lib/a_subject/09.bvh"), "x");
  WriteFile(dir.File("lib/a_subject/notes.txt"), "x");
  WriteFile(dir.File("lib/.hidden/zz.bvh"), "x");
  WriteFile(dir.File("lib/a_subject/.partial.bvh"), "x");
  WriteFile(dir.File("single.bvh"), "x");
  std::vector<BatchInput> found;
  ASSERT_TRUE(DiscoverInputs({dir.File("lib"), dir.File("single.bvh")}, &found).ok());
  std::vector<std::string> relative;
  for (const BatchInput& in : found) relative.push_back(in.relative);
  EXPECT_EQ(relative, (std::vector<std::string>{"a_subject/09.bvh", "b_subject/01.BVH", "b_subject/02.bvh", "single.bvh"}));
  EXPECT_EQ(found[0].path, dir.File("lib") + "/a_subject/09.bvh");

  // The same file twice is one input; two files that would share an output are an error.
  ASSERT_TRUE(DiscoverInputs({dir.File("single.bvh"), dir.File("single.bvh")}, &found).ok());
  EXPECT_EQ(found.size(), 1u);
  fs::create_directories(dir.File("other"));
  WriteFile(dir.File("other/single.bvh"), "y");
  const Status clash = DiscoverInputs({dir.File("single.bvh"), dir.File("other/single.bvh")}, &found);
  EXPECT_FALSE(clash.ok());
  EXPECT_NE(clash.message().find("same output"), std::string::npos) << clash.message();
  EXPECT_FALSE(DiscoverInputs({dir.File("missing")}, &found).ok());
  // A dangling symlink is an input (it fails when read, per clip), not a missing argument.
  ASSERT_EQ(::symlink(dir.File("nowhere.bvh").c_str(), dir.File("dangling.bvh").c_str()), 0);
  ASSERT_TRUE(DiscoverInputs({dir.File("dangling.bvh")}, &found).ok());
  EXPECT_EQ(found.size(), 1u);
}

TEST(BatchOutputRelative, MirrorsTheInputWithTheNewExtension) {
  EXPECT_EQ(BatchOutputRelative("cmu/01/01_01.bvh", "rigs/robot.glb", ".glb", false), "cmu/01/01_01.glb");
  EXPECT_EQ(BatchOutputRelative("01_01.bvh", "rigs/robot.glb", ".bvh", true), "robot/01_01.bvh");
}

TEST(SkeletonKey, IgnoresPrintNoiseButNotRealDifferences) {
  const std::vector<std::string> names = {"Hips", "Spine"};
  const std::vector<int> parents = {-1, 0};
  const std::string key = SkeletonKey(names, parents, {0, 0, 0, 0, 10, 0});
  EXPECT_EQ(key.size(), 16u);
  EXPECT_EQ(key, SkeletonKey(names, parents, {-5.35e-15, 0, 0, 0, 10.0000001, 0}));
  EXPECT_NE(key, SkeletonKey(names, parents, {0, 0, 0, 0, 10.01, 0}));
  EXPECT_NE(key, SkeletonKey({"Hips", "Chest"}, parents, {0, 0, 0, 0, 10, 0}));
  EXPECT_NE(key, SkeletonKey(names, {-1, -1}, {0, 0, 0, 0, 10, 0}));
}

TEST(RunPool, OneFailingTaskNeverStopsTheOthers) {
  constexpr int kTasks = 40;
  std::vector<std::atomic<int>> runs(kTasks);
  std::vector<std::string> status(kTasks, "");
  std::mutex mutex;
  DriverOptions options;
  options.jobs = 3;
  options.progress = ProgressStyle::kQuiet;
  RunPool(
      kTasks, options,
      [&](int i) {
        ++runs[i];
        if (i % 7 == 3) throw std::runtime_error("boom " + std::to_string(i));
        if (i % 11 == 5) throw 42;  // not even a std::exception
        std::lock_guard<std::mutex> lock(mutex);
        status[i] = "ok";
      },
      [&](int i, const std::string& message) {
        std::lock_guard<std::mutex> lock(mutex);
        status[i] = "failed: " + message;
      },
      [](int i) { return std::to_string(i); }, [&](int i) { return status[i]; });
  for (int i = 0; i < kTasks; ++i) {
    EXPECT_EQ(runs[i].load(), 1) << i;
    if (i % 7 == 3) {
      EXPECT_EQ(status[i], "failed: internal error: boom " + std::to_string(i));
    } else if (i % 11 == 5) {
      EXPECT_EQ(status[i], "failed: internal error: unknown exception");
    } else {
      EXPECT_EQ(status[i], "ok") << i;
    }
  }
}

ClipReport Clip(const std::string& input, const std::string& status) {
  ClipReport c;
  c.input = input;
  c.input_path = "/data/" + input;
  c.target = "robot.glb";
  c.output = input + ".glb";
  c.status = status;
  c.frames = 120;
  c.bones = 20;
  c.time_s = 0.25;
  c.limb_error_mean_deg = 0.5;
  c.limb_error_max_deg = 1.5;
  c.error = status == "failed" ? "x.bvh:3:1: expected ROOT" : "";
  c.cfg = "0123456789abcdef.cfg";
  c.cfg_source = "solved";
  c.skeleton = "0123456789abcdef";
  c.input_size = 1234;
  c.input_mtime_ns = 99;
  return c;
}

TEST(BatchReport, JsonRoundTrip) {
  BatchReport report;
  report.targets = {"robot.glb"};
  report.format = "glb";
  report.shard = Shard{1, 4};
  report.clips = {Clip("a.bvh", "ok"), Clip("b.bvh", "failed"), Clip("c.bvh", "skipped")};
  report.clips[2].limb_error_mean_deg = std::nan("");  // nothing measured: null in JSON
  BatchReport back;
  ASSERT_TRUE(ParseBatchReport(BatchReportToJson(report), "r.json", &back).ok());
  EXPECT_EQ(back.shard.index, 1);
  EXPECT_EQ(back.shard.count, 4);
  ASSERT_EQ(back.clips.size(), 3u);
  EXPECT_EQ(back.clips[1].error, "x.bvh:3:1: expected ROOT");
  EXPECT_EQ(back.clips[0].input_mtime_ns, 99);
  EXPECT_DOUBLE_EQ(back.clips[0].limb_error_max_deg, 1.5);
  EXPECT_TRUE(std::isnan(back.clips[2].limb_error_mean_deg));
  EXPECT_EQ(back.Count("failed"), 1);
  EXPECT_FALSE(ParseBatchReport("{\"clips\": 3}", "r.json", &back).ok());
  EXPECT_FALSE(ParseBatchReport("not json", "r.json", &back).ok());
}

TEST(MergeBatchReports, JoinsShardsAndPrefersWorkOverSkips) {
  TempDir dir;
  BatchReport a, b;
  a.shard = Shard{0, 2};
  b.shard = Shard{1, 2};
  a.clips = {Clip("a.bvh", "ok"), Clip("c.bvh", "skipped")};
  b.clips = {Clip("b.bvh", "failed"), Clip("c.bvh", "ok"), Clip("a.bvh", "skipped")};
  b.clips[1].frames = 777;
  WriteFile(dir.File("a.json"), BatchReportToJson(a));
  WriteFile(dir.File("b.json"), BatchReportToJson(b));
  BatchReport merged;
  ASSERT_TRUE(MergeBatchReports({dir.File("a.json"), dir.File("b.json")}, &merged).ok());
  ASSERT_EQ(merged.clips.size(), 3u);
  EXPECT_EQ(merged.clips[0].input, "a.bvh");
  EXPECT_EQ(merged.clips[0].status, "ok");
  EXPECT_EQ(merged.clips[1].status, "failed");
  EXPECT_EQ(merged.clips[2].status, "ok");
  EXPECT_EQ(merged.clips[2].frames, 777);
  EXPECT_EQ(merged.merged_from.size(), 2u);
  EXPECT_FALSE(MergeBatchReports({dir.File("a.json"), dir.File("missing.json")}, &merged).ok());
}

}  // namespace
}  // namespace bvhfit::app
