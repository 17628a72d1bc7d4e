// `batch` durability in groups (tools/app/batch.h BatchOptions::durable_group): outputs are
// renamed into place without an fsync each, one syncfs per group makes them durable, and
// only then does the journal (and, at the end, report.json) list them. The outputs are the
// same bytes whichever way they were made durable.
#include <filesystem>
#include <fstream>
#include <map>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "tests/test_util.h"
#include "tools/app/batch.h"

namespace bvhfit {
namespace {
namespace fs = std::filesystem;
using ::bvhfit::testing::ReadFile;
using ::bvhfit::testing::SharedDataset;
using ::bvhfit::testing::TempDir;
using ::bvhfit::testing::WriteFile;

// Seven short real clips (Bandai, Biovision) in one folder.
std::string SevenClips(const TempDir& dir) {
  const std::string clips = dir.File("clips");
  fs::create_directories(clips);
  int n = 0;
  for (const char* folder : {"bvh/bandai_namco", "bvh/biovision_classic"}) {
    for (const auto& e : fs::directory_iterator(SharedDataset(folder))) {
      if (e.path().extension() == ".bvh" && n < 7) {
        fs::copy_file(e.path(), fs::path(clips) / e.path().filename());
        ++n;
      }
    }
  }
  EXPECT_EQ(n, 7);
  return clips;
}

app::BatchReport RunGrouped(const std::string& clips, const std::string& out, const std::string& format, int group, int jobs,
                            bool resume = false) {
  app::BatchOptions options;
  options.inputs = {clips};
  options.targets = {SharedDataset("gltf/quaternius_cc0/RobotExpressive_robot.glb")};
  options.output_dir = out;
  options.format = format;
  options.durable_group = group;
  options.durable_max_wait_s = 1e9;  // groups close by count only, however slow the machine
  options.resume = resume;
  options.driver.jobs = jobs;
  options.driver.progress = app::ProgressStyle::kQuiet;
  app::BatchReport report;
  EXPECT_TRUE(app::RunBatch(options, &report).ok());
  return report;
}

TEST(BatchDurability, OneSyncfsPerGroupAndTheSameOutputsAsAnFsyncEach) {
  TempDir dir;
  const std::string clips = SevenClips(dir);
  for (const char* format : {"bvh", "glb"}) {
    const std::string grouped_dir = dir.File(std::string("grouped_") + format);
    const std::string each_dir = dir.File(std::string("each_") + format);
    // 7 clips in groups of 3: two full groups, then the last clip made durable at the end.
    const app::BatchReport grouped = RunGrouped(clips, grouped_dir, format, 3, 1);
    EXPECT_EQ(grouped.durable_syncs, 3) << format;
    const app::BatchReport each = RunGrouped(clips, each_dir, format, 1, 2);
    EXPECT_EQ(each.durable_syncs, 0) << format;  // the writers fsynced every output themselves
    ASSERT_EQ(grouped.clips.size(), 7u);
    ASSERT_EQ(each.clips.size(), 7u);
    int ok = 0;
    for (size_t i = 0; i < grouped.clips.size(); ++i) {
      const app::ClipReport& g = grouped.clips[i];
      EXPECT_EQ(g.status, each.clips[i].status) << g.input;
      if (g.status != "ok") continue;
      ++ok;
      EXPECT_EQ(ReadFile((fs::path(grouped_dir) / g.output).string()), ReadFile((fs::path(each_dir) / g.output).string()))
          << g.output;
    }
    EXPECT_GE(ok, 6) << format;
    // The report lists them, and the journal it replaces is gone.
    const std::string report = ReadFile((fs::path(grouped_dir) / "report.json").string());
    for (const app::ClipReport& g : grouped.clips) EXPECT_NE(report.find(g.output), std::string::npos) << g.output;
    EXPECT_FALSE(fs::exists(fs::path(grouped_dir) / ".report.json.journal"));
  }
}

TEST(BatchDurability, TwoJobsSyncEveryGroupAndListEveryClip) {
  TempDir dir;
  const std::string clips = SevenClips(dir);
  const app::BatchReport r = RunGrouped(clips, dir.File("out"), "bvh", 2, 2);
  // 7 clips in groups of 2 from two workers: three full groups and the last one at the end.
  EXPECT_EQ(r.durable_syncs, 4);
  ASSERT_EQ(r.clips.size(), 7u);
  for (const app::ClipReport& c : r.clips) {
    if (c.status == "ok") {
      EXPECT_TRUE(fs::exists(fs::path(dir.File("out")) / c.output)) << c.output;
    }
  }
}

std::string ThisBoot() {
  std::ifstream in("/proc/sys/kernel/random/boot_id");
  std::string id;
  std::getline(in, id);
  return id;
}

// What a run killed before its report leaves: the journal alone, its clip lines marked
// with `boot` (not synced yet), followed by a synced line when `synced`.
void LeaveJournalOnly(const std::string& out, const std::string& boot, bool synced) {
  const std::string report_path = (fs::path(out) / "report.json").string();
  const nlohmann::json report = nlohmann::json::parse(ReadFile(report_path));
  std::string journal;
  for (nlohmann::json clip : report["clips"]) {
    clip["unsynced_boot_id"] = boot;
    journal += clip.dump() + "\n";
  }
  if (synced) journal += "{\"synced\":true}\n";
  fs::remove(report_path);
  WriteFile((fs::path(out) / ".report.json.journal").string(), journal);
}

int CountStatus(const app::BatchReport& r, const std::string& status) {
  int n = 0;
  for (const app::ClipReport& c : r.clips) n += c.status == status;
  return n;
}

TEST(BatchDurability, ResumeTrustsUnsyncedLinesOnlyFromThisBoot) {
  TempDir dir;
  const std::string clips = SevenClips(dir), out = dir.File("out");
  const int ok = CountStatus(RunGrouped(clips, out, "bvh", 64, 1), "ok");
  ASSERT_GE(ok, 6);
  ASSERT_FALSE(ThisBoot().empty());
  // Killed (kill -9) on this boot: the kernel kept every output, so nothing is redone.
  LeaveJournalOnly(out, ThisBoot(), false);
  EXPECT_EQ(CountStatus(RunGrouped(clips, out, "bvh", 64, 1, true), "skipped"), ok);
  // The machine restarted since (another boot id) and no syncfs covered them: all redone.
  LeaveJournalOnly(out, "00000000-0000-0000-0000-000000000000", false);
  EXPECT_EQ(CountStatus(RunGrouped(clips, out, "bvh", 64, 1, true), "ok"), ok);
  // A synced line after them: durable whatever the boot, so kept.
  LeaveJournalOnly(out, "00000000-0000-0000-0000-000000000000", true);
  EXPECT_EQ(CountStatus(RunGrouped(clips, out, "bvh", 64, 1, true), "skipped"), ok);
}

}  // namespace
}  // namespace bvhfit
