// `bvhfit batch` under hostile conditions (issue 15): a FIFO among the clips, a clip whose
// world positions overflow, an OUTDIR that holds the target rig, a rig or clip replaced
// before --resume, a second run into the same OUTDIR, SIGTERM and kill -9 mid-write, a
// damaged report. Each test spawns build/bin/bvhfit on small generated inputs.
#include <fcntl.h>
#include <signal.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <map>
#include <regex>
#include <set>
#include <thread>

#include <fmt/format.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "src/bvh.h"
#include "src/io.h"
#include "src/temp_registry.h"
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

// A real clip, at most `max_frames` frames, every OFFSET times `offset_scale`, frames
// repeated `repeat` times (a long clip for the signal tests).
void WriteClip(const std::string& to, std::int64_t max_frames, double offset_scale = 1.0, int repeat = 1) {
  RawBvh bvh;
  ASSERT_TRUE(ReadBvhFile(SharedDataset("bvh/biovision_classic/example1.bvh"), BvhReadOptions{}, &bvh).ok());
  testing::KeepFirstFrames(max_frames, &bvh);
  for (BvhJoint& j : bvh.joints) {
    for (int k = 0; k < 3; ++k) j.offset[k] *= offset_scale;
  }
  const std::vector<double> once = bvh.values;
  for (int r = 1; r < repeat; ++r) bvh.values.insert(bvh.values.end(), once.begin(), once.end());
  bvh.num_frames *= repeat;
  testing::WriteBvhClip(bvh, to, /*decimals=*/4);
}

json ReadJson(const std::string& path) {
  json j = json::parse(ReadFile(path), nullptr, false);
  EXPECT_FALSE(j.is_discarded()) << path;
  return j;
}

std::map<std::string, json> ClipsByInput(const json& report) {
  std::map<std::string, json> out;
  for (const json& c : report["clips"]) out[c["input"].get<std::string>()] = c;
  return out;
}

// Every `.NAME.tmpXXXXXXXX` below `root`.
std::vector<std::string> Temps(const std::string& root) {
  std::vector<std::string> out;
  std::error_code ec;
  for (fs::recursive_directory_iterator it(root, ec), end; !ec && it != end; it.increment(ec)) {
    if (!OutputNameOfTemp(it->path().filename().string()).empty()) out.push_back(it->path().string());
  }
  return out;
}

// build/bin/bvhfit in the background, output discarded.
pid_t Spawn(const std::vector<std::string>& args) {
  const pid_t pid = ::fork();
  if (pid == 0) {
    const int null_fd = ::open("/dev/null", O_RDWR);
    ::dup2(null_fd, 0);
    ::dup2(null_fd, 1);
    ::dup2(null_fd, 2);
    // A background job may inherit SIGINT ignored; the tests send it on purpose.
    ::signal(SIGINT, SIG_DFL);
    ::signal(SIGTERM, SIG_DFL);
    std::string cli = ::bvhfit::testing::CliPath();
    std::vector<std::string> copies = args;
    std::vector<char*> argv{cli.data()};
    for (std::string& a : copies) argv.push_back(a.data());
    argv.push_back(nullptr);
    ::execv(cli.c_str(), argv.data());
    ::_exit(127);
  }
  return pid;
}

// Waits up to `seconds` for `pid`; kills it (and returns false) when it is still running.
bool WaitFor(pid_t pid, double seconds, int* status) {
  const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  while (std::chrono::steady_clock::now() < until) {
    if (::waitpid(pid, status, WNOHANG) == pid) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  ::kill(pid, SIGKILL);
  ::waitpid(pid, status, 0);
  return false;
}

// Polls until a temporary file of output `name` that is not in `stale` appears below
// `root` (the child is writing it).
bool WaitForTemp(const std::string& root, const std::string& name, const std::vector<std::string>& stale, pid_t pid,
                 double seconds) {
  const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  while (std::chrono::steady_clock::now() < until) {
    for (const std::string& temp : Temps(root)) {
      if (IsTempNameOf(fs::path(temp).filename().string(), name) &&
          std::find(stale.begin(), stale.end(), temp) == stale.end()) {
        return true;
      }
    }
    siginfo_t info{};
    // Finished first (peeked at, not reaped: the caller waits for it).
    if (::waitid(P_PID, static_cast<id_t>(pid), &info, WEXITED | WNOHANG | WNOWAIT) == 0 && info.si_pid == pid) {
      return false;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  return false;
}

class BatchReliabilityTest : public ::testing::Test {
 protected:
  void SetUp() override {
    in_ = dir_.File("in");
    out_ = dir_.File("out");
    rig_ = dir_.File("rigs/rig.bvh");
    WriteClip(in_ + "/a.bvh", 20);
    WriteClip(in_ + "/sub/b.bvh", 30);
    WriteClip(rig_, 1);  // a BVH rig: the clip's skeleton
  }
  std::vector<std::string> Batch(std::vector<std::string> extra = {}) {
    std::vector<std::string> args{"batch", in_, "--target", rig_, "-o", out_, "--jobs", "2", "--progress", "none"};
    args.insert(args.end(), extra.begin(), extra.end());
    return args;
  }
  TempDir dir_;
  std::string in_, out_, rig_;
};

// Item 5: a FIFO named x.bvh used to block the run before its first clip.
TEST_F(BatchReliabilityTest, FifoAmongClipsIsListedAndNeverOpened) {
  ASSERT_EQ(::mkfifo((in_ + "/x.bvh").c_str(), 0644), 0);
  const pid_t pid = Spawn(Batch());
  int status = 0;
  ASSERT_TRUE(WaitFor(pid, 60.0, &status)) << "batch blocked on the FIFO";
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 0);
  const json report = ReadJson(out_ + "/report.json");
  auto clips = ClipsByInput(report);
  EXPECT_EQ(clips.size(), 2u) << report.dump(1);
  EXPECT_EQ(clips["a.bvh"]["status"], "ok");
  EXPECT_EQ(clips["sub/b.bvh"]["status"], "ok");
  ASSERT_EQ(report["skipped_files"].size(), 1u) << report.dump(1);
  EXPECT_EQ(report["skipped_files"][0]["input"], "x.bvh");
  EXPECT_EQ(report["skipped_files"][0]["reason"], "not a regular file");
  // The summary says so too.
  const auto run = RunCli(Batch({"--resume"}));
  EXPECT_NE(run.out.find("x.bvh: not a regular file"), std::string::npos) << run.out;
}

// Item 1: one clip whose OFFSETs are each finite (1e308) but whose world positions overflow
// used to abort the whole run (no report, other clips lost, a temporary left).
TEST_F(BatchReliabilityTest, OverflowingClipFailsAloneAndTheRunGoesOn) {
  // The largest OFFSET becomes 1e308; each stays finite, their sums along a leg do not.
  WriteClip(in_ + "/huge.bvh", 20, 1e308 / 18.65);
  const auto run = RunCli(Batch());
  EXPECT_EQ(run.exit_code, 1) << run.out << run.err;
  const json report = ReadJson(out_ + "/report.json");
  auto clips = ClipsByInput(report);
  EXPECT_EQ(clips["a.bvh"]["status"], "ok") << report.dump(1);
  EXPECT_EQ(clips["sub/b.bvh"]["status"], "ok");
  EXPECT_EQ(clips["huge.bvh"]["status"], "failed");
  const std::string error = clips["huge.bvh"]["error"].get<std::string>();
  EXPECT_NE(error.find("huge.bvh"), std::string::npos) << error;
  EXPECT_FALSE(fs::exists(out_ + "/huge.bvh"));
  EXPECT_TRUE(Temps(out_).empty());
  RawBvh huge;
  if (ReadBvhFile(in_ + "/huge.bvh", BvhReadOptions{}, &huge).ok()) {
    // The reader takes each OFFSET: the batch's own check names the overflow.
    EXPECT_NE(error.find("world position overflows"), std::string::npos) << error;
  }
}

// The rig is used by every clip: one whose rest overflows is bad setup (exit 2), not one
// abort or N identical failures.
TEST_F(BatchReliabilityTest, RigWhoseRestOverflowsIsBadSetup) {
  WriteClip(rig_, 1, 1e308 / 18.65);
  const auto run = RunCli(Batch());
  EXPECT_EQ(run.exit_code, 2) << run.out << run.err;
  EXPECT_NE(run.err.find("rig.bvh"), std::string::npos) << run.err;
  EXPECT_FALSE(fs::exists(out_ + "/a.bvh"));
}

TEST(CheckFiniteWorldPositions, FindsTheJointAndFrameThatOverflow) {
  RawBvh bvh;
  ASSERT_TRUE(ReadBvhFile(SharedDataset("bvh/biovision_classic/example1.bvh"), BvhReadOptions{}, &bvh).ok());
  EXPECT_TRUE(app::CheckFiniteWorldPositions(bvh, "example1.bvh").ok());
  RawBvh at_rest = bvh;
  for (BvhJoint& j : at_rest.joints) {
    for (int k = 0; k < 3; ++k) j.offset[k] = j.offset[k] != 0.0 ? std::copysign(1e308, j.offset[k]) : 0.0;
  }
  const Status rest = app::CheckFiniteWorldPositions(at_rest, "example1.bvh");
  ASSERT_FALSE(rest.ok());
  EXPECT_NE(rest.message().find("at rest"), std::string::npos) << rest.message();
  // Finite OFFSETs, a root position of 1e200 in frame 1 (squared, it overflows).
  RawBvh in_frame = bvh;
  ASSERT_GE(in_frame.num_frames, 2);
  in_frame.values[static_cast<size_t>(1 * in_frame.num_columns)] = 1e200;
  const Status frame = app::CheckFiniteWorldPositions(in_frame, "example1.bvh");
  ASSERT_FALSE(frame.ok());
  EXPECT_NE(frame.message().find("in frame 1"), std::string::npos) << frame.message();
}

// Item 10: a clip named like the rig, OUTDIR the rig's folder: the output would be the rig.
TEST_F(BatchReliabilityTest, OutputOntoTheTargetRigIsRefused) {
  WriteClip(in_ + "/rig.bvh", 20, 1.5);  // another skeleton, so a write would show
  const std::string rig_before = ReadFile(rig_);
  const auto run = RunCli({"batch", in_, "--target", rig_, "-o", fs::path(rig_).parent_path().string(), "--jobs", "1",
                           "--progress", "none"});
  EXPECT_EQ(run.exit_code, 1) << run.out << run.err;
  EXPECT_EQ(ReadFile(rig_), rig_before) << "the target rig was overwritten";
  const auto clips = ClipsByInput(ReadJson(fs::path(rig_).parent_path().string() + "/report.json"));
  ASSERT_TRUE(clips.count("rig.bvh"));
  EXPECT_EQ(clips.at("rig.bvh")["status"], "failed");
  const std::string error = clips.at("rig.bvh")["error"].get<std::string>();
  EXPECT_NE(error.find("would overwrite the input"), std::string::npos) << error;
  EXPECT_NE(error.find("target rig"), std::string::npos) << error;
  EXPECT_EQ(clips.at("a.bvh")["status"], "ok");

  // A hard link to the rig at an output's place is the rig too.
  const std::string out = dir_.File("linked");
  fs::create_directories(out);
  fs::create_hard_link(rig_, out + "/a.bvh");
  const auto linked = RunCli({"batch", in_ + "/a.bvh", "--target", rig_, "-o", out, "--progress", "none"});
  EXPECT_EQ(linked.exit_code, 1) << linked.out << linked.err;
  EXPECT_EQ(ReadFile(rig_), rig_before);
}

// Item 16: --resume must redo what no longer matches what an output was made from.
TEST_F(BatchReliabilityTest, ResumeRedoesWhatChangedAndOnlyThat) {
  ASSERT_EQ(RunCli(Batch()).exit_code, 0);
  auto clips = ClipsByInput(ReadJson(out_ + "/report.json"));
  for (const auto& [name, c] : clips) {
    EXPECT_EQ(c["rig_hash"].get<std::string>().size(), 16u) << c.dump();
    EXPECT_EQ(c["input_hash"].get<std::string>().size(), 16u) << c.dump();
    EXPECT_EQ(c["cfg_hash"].get<std::string>().size(), 16u) << c.dump();
  }
  ASSERT_EQ(RunCli(Batch({"--resume"})).exit_code, 0);
  for (const auto& [name, c] : ClipsByInput(ReadJson(out_ + "/report.json"))) EXPECT_EQ(c["status"], "skipped") << name;

  // The rig replaced at the same path (another rest pose): every clip is redone onto it.
  WriteClip(rig_, 1, 2.0);
  RawBvh new_rig;
  ASSERT_TRUE(ReadBvhFile(rig_, BvhReadOptions{}, &new_rig).ok());
  ASSERT_EQ(RunCli(Batch({"--resume"})).exit_code, 0);
  clips = ClipsByInput(ReadJson(out_ + "/report.json"));
  for (const auto& [name, c] : clips) EXPECT_EQ(c["status"], "ok") << name << " kept the old rig's output";
  RawBvh output;
  ASSERT_TRUE(ReadBvhFile(out_ + "/a.bvh", BvhReadOptions{}, &output).ok());
  ASSERT_EQ(output.joints.size(), new_rig.joints.size());
  for (size_t j = 0; j < output.joints.size(); ++j) {
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(output.joints[j].offset[k], new_rig.joints[j].offset[k], 1e-3) << j;
  }

  // A clip changed in place with the same size and modification time: its bytes say so.
  struct stat before;
  ASSERT_EQ(::stat((in_ + "/a.bvh").c_str(), &before), 0);
  std::string text = ReadFile(in_ + "/a.bvh");
  const size_t motion = text.find("Frame Time:");
  ASSERT_NE(motion, std::string::npos);
  const size_t digit = text.find_first_of("12345678", text.find('\n', motion));
  ASSERT_NE(digit, std::string::npos);
  text[digit] = text[digit] == '1' ? '2' : '1';
  WriteFile(in_ + "/a.bvh", text);
  const struct timespec times[2] = {before.st_atim, before.st_mtim};
  ASSERT_EQ(::utimensat(AT_FDCWD, (in_ + "/a.bvh").c_str(), times, 0), 0);
  ASSERT_EQ(RunCli(Batch({"--resume"})).exit_code, 0);
  clips = ClipsByInput(ReadJson(out_ + "/report.json"));
  EXPECT_EQ(clips["a.bvh"]["status"], "ok");
  EXPECT_EQ(clips["sub/b.bvh"]["status"], "skipped");

  // An option that changes the output.
  ASSERT_EQ(RunCli(Batch({"--resume", "--scale", "2"})).exit_code, 0);
  for (const auto& [name, c] : ClipsByInput(ReadJson(out_ + "/report.json"))) EXPECT_EQ(c["status"], "ok") << name;

  // A solved cfg edited by hand in OUTDIR is not what the outputs were made from.
  ASSERT_EQ(RunCli(Batch({"--resume", "--scale", "2"})).exit_code, 0);
  clips = ClipsByInput(ReadJson(out_ + "/report.json"));
  const std::string cfg = out_ + "/" + clips["a.bvh"]["cfg"].get<std::string>();
  WriteFile(cfg, ReadFile(cfg) + "# edited\n");
  ASSERT_EQ(RunCli(Batch({"--resume", "--scale", "2"})).exit_code, 0);
  for (const auto& [name, c] : ClipsByInput(ReadJson(out_ + "/report.json"))) EXPECT_EQ(c["status"], "ok") << name;
}

// Entries whose content hashes are of another algorithm (an older bvhfit's FNV-1a, which
// wrote no "hash") cannot vouch for an output: resume redoes those clips, says so, and
// still skips the rest.
TEST_F(BatchReliabilityTest, ResumeRedoesEntriesHashedByAnotherAlgorithm) {
  ASSERT_EQ(RunCli(Batch()).exit_code, 0);
  json report = ReadJson(out_ + "/report.json");
  ASSERT_GE(report["clips"].size(), 2u);
  for (json& c : report["clips"]) {
    EXPECT_EQ(c["hash"], "xxh3-64") << c.dump();
    EXPECT_EQ(c["input_hash"], app::ContentHashHex(ReadFile(c["input_path"].get<std::string>()))) << c.dump();
    EXPECT_EQ(c["rig_hash"], app::ContentHashHex(ReadFile(rig_))) << c.dump();
  }
  json& older = report["clips"][0];
  const std::string redone = older["input"];
  older.erase("hash");
  older["input_hash"] = fmt::format("{:016x}", app::StableHash64(ReadFile(older["input_path"].get<std::string>())));
  WriteFile(out_ + "/report.json", report.dump(2));
  const auto run = RunCli(Batch({"--resume"}));
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_NE(run.err.find("1 earlier entry holds content hashes of another algorithm (fnv1a-64, not xxh3-64)"),
            std::string::npos) << run.err;
  for (const auto& [name, c] : ClipsByInput(ReadJson(out_ + "/report.json"))) {
    EXPECT_EQ(c["status"], name == redone ? "ok" : "skipped") << name;
    EXPECT_EQ(c["hash"], "xxh3-64") << name;
  }
}

// Holds a POSIX record lock in a child process until killed: another run in progress.
pid_t HoldLock(const std::vector<std::pair<std::string, short>>& locks) {
  int ready[2];
  if (::pipe(ready) != 0) return -1;
  const pid_t pid = ::fork();
  if (pid == 0) {
    for (const auto& [path, kind] : locks) {
      const int fd = ::open(path.c_str(), O_RDWR | O_CREAT, 0644);
      struct flock lock {};
      lock.l_type = kind;
      lock.l_whence = SEEK_SET;
      if (fd < 0 || ::fcntl(fd, F_SETLK, &lock) != 0) ::_exit(1);
    }
    (void)!::write(ready[1], "x", 1);
    for (;;) ::pause();
  }
  char c;
  ::close(ready[1]);
  const bool ok = ::read(ready[0], &c, 1) == 1;
  ::close(ready[0]);
  return ok ? pid : -1;
}

void Kill(pid_t pid) {
  ::kill(pid, SIGKILL);
  int status;
  ::waitpid(pid, &status, 0);
}

// Item 17: a second run into the same OUTDIR is refused, naming the lock and the other pid;
// the lock dies with its process (kill -9); shards of one job run side by side.
TEST_F(BatchReliabilityTest, SecondRunIntoTheSameOutdirIsRefused) {
  fs::create_directories(out_);
  const std::string lock = out_ + "/" + app::kBatchLockName;
  const pid_t other = HoldLock({{lock, F_WRLCK}});
  ASSERT_GT(other, 0);
  const auto refused = RunCli(Batch());
  EXPECT_EQ(refused.exit_code, 2) << refused.out << refused.err;
  EXPECT_NE(refused.err.find(".bvhfit-batch.lock"), std::string::npos) << refused.err;
  EXPECT_NE(refused.err.find("pid " + std::to_string(other)), std::string::npos) << refused.err;
  EXPECT_FALSE(fs::exists(out_ + "/report.json"));
  Kill(other);
  const auto after = RunCli(Batch());
  EXPECT_EQ(after.exit_code, 0) << after.err;

  // Shard 0/2 running: shard 1/2 may run beside it, shard 0/2 and a whole run may not.
  const pid_t shard0 = HoldLock({{lock, F_RDLCK}, {out_ + "/" + app::BatchShardLockName({0, 2}), F_WRLCK}});
  ASSERT_GT(shard0, 0);
  EXPECT_EQ(RunCli(Batch({"--shard", "1/2"})).exit_code, 0);
  const auto same_shard = RunCli(Batch({"--shard", "0/2"}));
  EXPECT_EQ(same_shard.exit_code, 2);
  EXPECT_NE(same_shard.err.find("pid " + std::to_string(shard0)), std::string::npos) << same_shard.err;
  EXPECT_EQ(RunCli(Batch()).exit_code, 2);
  Kill(shard0);
}

class BatchSignalTest : public BatchReliabilityTest {
 protected:
  void SetUp() override {
    BatchReliabilityTest::SetUp();
    // Long enough that the output's temporary file exists for a while (BVH output is
    // written frame by frame as it is made).
    WriteClip(in_ + "/long.bvh", 2, 1.0, 10000);  // example1 has 2 frames: 20,000
  }
  // Starts a batch (--resume), waits until it writes a temporary, sends `signal_number`.
  void InterruptMidWrite(int signal_number, int* status) {
    const std::vector<std::string> stale = Temps(out_);  // an earlier kill -9's
    const pid_t pid =
        Spawn({"batch", in_, "--target", rig_, "-o", out_, "--jobs", "1", "--progress", "none", "--resume"});
    ASSERT_TRUE(WaitForTemp(out_, "long.bvh", stale, pid, 60.0)) << "the run never wrote long.bvh's temporary (too fast?)";
    ::kill(pid, signal_number);
    ASSERT_TRUE(WaitFor(pid, 30.0, status));
  }
};

// Item 12: SIGTERM/SIGINT mid-write remove the temporary; kill -9 leaves it, and the next
// run removes the ones it owns, and only those.
TEST_F(BatchSignalTest, TermAndIntRemoveTemporariesAndResumeRemovesStaleOnes) {
  for (int signal_number : {SIGTERM, SIGINT}) {
    int status = 0;
    InterruptMidWrite(signal_number, &status);
    EXPECT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == signal_number) << "exit status " << status;
    EXPECT_EQ(Temps(out_), std::vector<std::string>{}) << "signal " << signal_number;
  }
  int status = 0;
  InterruptMidWrite(SIGKILL, &status);
  const std::vector<std::string> stale = Temps(out_);
  ASSERT_FALSE(stale.empty()) << "kill -9 runs no handler; the temporary should still be there";
  // Someone else's temporary in OUTDIR: not an output of this run, so kept.
  const std::string foreign = out_ + "/.notes.txt.tmp0123abcd";
  WriteFile(foreign, "x");
  const auto resumed = RunCli(Batch({"--resume"}));
  EXPECT_EQ(resumed.exit_code, 0) << resumed.err;  // the killed run's lock died with it
  EXPECT_NE(resumed.err.find("removed"), std::string::npos) << resumed.err;
  for (const std::string& t : stale) EXPECT_FALSE(fs::exists(t)) << t;
  EXPECT_TRUE(fs::exists(foreign));
  const auto clips = ClipsByInput(ReadJson(out_ + "/report.json"));
  EXPECT_EQ(clips.at("long.bvh")["status"], "ok");
  // a.bvh (sorted before long.bvh, --jobs 1) was finished before the kill: the journal says so.
  EXPECT_EQ(clips.at("a.bvh")["status"], "skipped");
}

// A journal line torn by kill -9 must not swallow the line the next run appends after it.
TEST_F(BatchSignalTest, JournalLineAfterATornOneIsKept) {
  int status = 0;
  InterruptMidWrite(SIGKILL, &status);
  const std::string journal = out_ + "/.report.json.journal";
  ASSERT_TRUE(fs::exists(journal));
  WriteFile(journal, ReadFile(journal) + "{\"input\": \"sub/b.bv");  // torn: no newline
  WriteClip(in_ + "/a.bvh", 2, 1.25);  // changed: the next run redoes it and journals it
  InterruptMidWrite(SIGKILL, &status);
  const auto resumed = RunCli(Batch({"--resume"}));
  EXPECT_EQ(resumed.exit_code, 0) << resumed.err;
  EXPECT_EQ(ClipsByInput(ReadJson(out_ + "/report.json")).at("a.bvh")["status"], "skipped");
}

// The hook itself: AtomicFile registers its temporary; the handler's cleanup removes it.
TEST(TempRegistry, RegisteredTemporaryIsRemovedByTheCleanup) {
  TempDir dir;
  AtomicFile file;
  ASSERT_TRUE(file.Open(dir.File("out.bin")).ok());
  std::vector<std::string> temps = Temps(dir.path());
  ASSERT_EQ(temps.size(), 1u);
  EXPECT_TRUE(IsTempNameOf(fs::path(temps[0]).filename().string(), "out.bin"));
  RemoveRegisteredTempFiles();
  EXPECT_FALSE(fs::exists(temps[0]));
  EXPECT_EQ(OutputNameOfTemp(".a.glb.tmp0000beef"), "a.glb");
  EXPECT_EQ(OutputNameOfTemp(".a.glb.tmp0000BEEF"), "");
  EXPECT_EQ(OutputNameOfTemp("a.glb.tmp0000beef"), "");
  EXPECT_EQ(OutputNameOfTemp(".a.glb.tmp000beef"), "");
}

// Item 18: a damaged report is an error naming file, line and column, for --resume and
// for --merge-reports; a deeply nested one is refused before parsing.
TEST_F(BatchReliabilityTest, DamagedReportIsAnErrorWithLineAndColumn) {
  ASSERT_EQ(RunCli(Batch()).exit_code, 0);
  const std::string report = out_ + "/report.json";
  const std::string text = ReadFile(report);
  WriteFile(report, text.substr(0, text.size() / 2));
  const auto resumed = RunCli(Batch({"--resume"}));
  EXPECT_EQ(resumed.exit_code, 2) << resumed.out;
  EXPECT_TRUE(std::regex_search(resumed.err, std::regex("report\\.json:[0-9]+:[0-9]+: "))) << resumed.err;
  EXPECT_NE(resumed.err.find("remove it"), std::string::npos) << resumed.err;
  const auto merged = RunCli({"batch", "--merge-reports", report, "-o", dir_.File("all.json")});
  EXPECT_EQ(merged.exit_code, 2);
  EXPECT_TRUE(std::regex_search(merged.err, std::regex("report\\.json:[0-9]+:[0-9]+: "))) << merged.err;
  EXPECT_FALSE(fs::exists(dir_.File("all.json")));

  WriteFile(dir_.File("deep.json"), std::string(100000, '[') + std::string(100000, ']'));
  const auto deep = RunCli({"batch", "--merge-reports", dir_.File("deep.json"), "-o", dir_.File("all.json")});
  EXPECT_EQ(deep.exit_code, 2) << deep.err;
  EXPECT_NE(deep.err.find("deep.json:1:65: "), std::string::npos) << deep.err;
}

TEST(ParseBatchReport, ErrorsNameLineColumnOrEntry) {
  app::BatchReport report;
  const Status cut = app::ParseBatchReport("{\n  \"tool\": \"bvhfit batch\",\n  \"clips\": [\n    {\"input\": ", "r.json",
                                           &report);
  ASSERT_FALSE(cut.ok());
  EXPECT_EQ(cut.message().rfind("r.json:4:", 0), 0u) << cut.message();
  const Status bad_entry =
      app::ParseBatchReport(R"({"tool": "bvhfit batch", "clips": [{"input": "a"}, {"frames": "many"}]})", "r.json", &report);
  ASSERT_FALSE(bad_entry.ok());
  EXPECT_NE(bad_entry.message().find("\"clips\"[1]"), std::string::npos) << bad_entry.message();
}

}  // namespace
}  // namespace bvhfit
