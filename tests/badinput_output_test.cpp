// Output safety, through the CLI: `-o` naming an input (by the same string, through
// "dir/../", a symlink or a hard link) is refused with exit 2 for every writing command;
// inputs are never opened for writing, even on success (watched with inotify, which sees
// any close of a write-mode descriptor, and checked by bytes, mtime and inode, because
// the tests may run as root, which ignores read-only permissions); a failed run leaves
// no file behind, including a failure after the temporary output was created.
#include <sys/inotify.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <filesystem>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "tests/badinput_util.h"
#include "tests/test_util.h"

namespace bvhfit::testing {
namespace {
namespace fs = std::filesystem;

constexpr int kExample1Joints = 18;

std::string IdentityCfg() {
  std::string s = "# identity\n";
  for (int j = 0; j < kExample1Joints; ++j) s += std::to_string(j) + ";" + std::to_string(j) + ";(0,0,0);(0,0,0);(0,0,0);(0,0,0);\n";
  return s;
}

// A two-bone ASF and a two-frame AMC (CMU's format, for `convert`).
const char kAsf[] =
    ":version 1.10\n:name tiny\n:units\n  mass 1.0\n  length 1.0\n  angle deg\n:documentation\n  test\n"
    ":root\n  order TX TY TZ RX RY RZ\n  axis XYZ\n  position 0 0 0\n  orientation 0 0 0\n"
    ":bonedata\n  begin\n    id 1\n    name lfemur\n    direction 0 -1 0\n    length 5\n    axis 0 0 0 XYZ\n"
    "    dof rx ry rz\n    limits (-180 180)\n           (-180 180)\n           (-180 180)\n  end\n"
    ":hierarchy\n  begin\n    root lfemur\n  end\n";
const char kAmc[] = ":FULLY-SPECIFIED\n:DEGREES\n1\nroot 0 0 0 0 0 0\nlfemur 10 0 0\n2\nroot 0 1 0 0 0 0\nlfemur 20 0 0\n";

struct FileState {
  std::string bytes;
  struct timespec mtime {};
  ino_t inode = 0;
};

FileState Snapshot(const std::string& path) {
  FileState s;
  struct stat st {};
  EXPECT_EQ(::stat(path.c_str(), &st), 0) << path;
  s.bytes = ReadFile(path);
  s.mtime = st.st_mtim;
  s.inode = st.st_ino;
  return s;
}

void ExpectUnchanged(const std::string& path, const FileState& before) {
  const FileState after = Snapshot(path);
  EXPECT_EQ(after.bytes, before.bytes) << path << " changed";
  EXPECT_EQ(after.mtime.tv_sec, before.mtime.tv_sec) << path;
  EXPECT_EQ(after.mtime.tv_nsec, before.mtime.tv_nsec) << path;
  EXPECT_EQ(after.inode, before.inode) << path << " was replaced";
}

// Records every write-ish event on a set of files while a command runs.
class WriteWatch {
 public:
  explicit WriteWatch(const std::vector<std::string>& paths) : fd_(inotify_init1(IN_NONBLOCK | IN_CLOEXEC)) {
    EXPECT_GE(fd_, 0);
    for (const std::string& p : paths) {
      const int wd = inotify_add_watch(fd_, p.c_str(),
                                       IN_CLOSE_WRITE | IN_MODIFY | IN_ATTRIB | IN_MOVE_SELF | IN_DELETE_SELF);
      EXPECT_GE(wd, 0) << p;
      names_.push_back(p);
    }
  }
  ~WriteWatch() { ::close(fd_); }
  // Events since construction, as "path: mask" strings (empty when none).
  std::vector<std::string> Events() {
    std::vector<std::string> out;
    alignas(inotify_event) char buffer[4096];
    ssize_t n;
    while ((n = ::read(fd_, buffer, sizeof buffer)) > 0) {
      for (char* p = buffer; p < buffer + n;) {
        const auto* e = reinterpret_cast<const inotify_event*>(p);
        const std::string name = e->wd >= 1 && e->wd <= static_cast<int>(names_.size()) ? names_[e->wd - 1] : "?";
        out.push_back(name + ": mask " + std::to_string(e->mask));
        p += sizeof(inotify_event) + e->len;
      }
    }
    return out;
  }

 private:
  int fd_;
  std::vector<std::string> names_;
};

class OutputSafety : public ::testing::Test {
 protected:
  void SetUp() override {
    const std::string bvh = ReadFile(SharedDataset("bvh/biovision_classic/example1.bvh"));
    ASSERT_FALSE(bvh.empty());
    src_ = dir_.File("walk.bvh");
    tgt_ = dir_.File("rig.bvh");
    cfg_ = dir_.File("walk.cfg");
    asf_ = dir_.File("tiny.asf");
    amc_ = dir_.File("tiny.amc");
    WriteFile(src_, bvh);
    WriteFile(tgt_, bvh);
    WriteFile(cfg_, IdentityCfg());
    WriteFile(asf_, kAsf);
    WriteFile(amc_, kAmc);
    for (const std::string& p : Inputs()) fs::permissions(p, fs::perms::owner_read | fs::perms::group_read | fs::perms::others_read);
  }

  std::vector<std::string> Inputs() const { return {src_, tgt_, cfg_, asf_, amc_}; }

  // The command line for each writing command, with `out` as its output.
  std::vector<std::string> Command(const std::string& name, const std::string& out) const {
    if (name == "clean") return {"clean", src_, "-o", out};
    if (name == "crop") return {"crop", src_, "--frames", "0:1", "-o", out};
    if (name == "apply") return {"apply", src_, tgt_, "--cfg", cfg_, "-o", out};
    if (name == "retarget") return {"retarget", src_, tgt_, "-o", out};
    if (name == "solve") return {"solve", src_, tgt_, "-o", out};
    if (name == "convert") return {"convert", amc_, "--asf", asf_, "-o", out};
    ADD_FAILURE() << name;
    return {};
  }
  // Which inputs each command reads (an -o naming any of them must be refused).
  std::vector<std::string> InputsOf(const std::string& name) const {
    if (name == "clean" || name == "crop") return {src_};
    if (name == "apply") return {src_, tgt_, cfg_};
    if (name == "retarget" || name == "solve") return {src_, tgt_};
    return {amc_, asf_};
  }

  // Runs the command with -o = `out` (an alias of `input`) and checks it was refused and
  // nothing on disk moved.
  void ExpectRefused(const std::string& name, const std::string& input, const std::string& out) {
    SCOPED_TRACE(name + " -o " + out);
    std::vector<FileState> before;
    for (const std::string& p : Inputs()) before.push_back(Snapshot(p));
    const std::vector<std::string> listing = ListDir(dir_.path());
    WriteWatch watch(Inputs());
    const CliResult r = RunCli(Command(name, out));
    EXPECT_EQ(r.exit_code, 2) << r.err;
    EXPECT_NE(r.err.find("bvhfit: "), std::string::npos) << r.err;
    EXPECT_EQ(watch.Events(), std::vector<std::string>{});
    for (size_t i = 0; i < Inputs().size(); ++i) ExpectUnchanged(Inputs()[i], before[i]);
    EXPECT_EQ(ListDir(dir_.path()), listing) << "a file appeared or vanished";
  }

  TempDir dir_;
  std::string src_, tgt_, cfg_, asf_, amc_;
};

const char* const kWriters[] = {"clean", "crop", "apply", "retarget", "solve", "convert"};

std::string OutputName(const std::string& command) {
  if (command == "solve") return "out.cfg";
  return "out.bvh";
}

TEST_F(OutputSafety, EachCommandSucceedsWithoutTouchingItsInputs) {
  // The guard for the refusals below: with a fresh -o each command works, writes only
  // its output (retarget also OUT.cfg beside it) and never opens an input for writing.
  for (const char* name : kWriters) {
    SCOPED_TRACE(name);
    const std::string out = dir_.File(std::string("ok_") + name + "_" + OutputName(name));
    std::vector<FileState> before;
    for (const std::string& p : Inputs()) before.push_back(Snapshot(p));
    std::vector<std::string> expected = ListDir(dir_.path());
    WriteWatch watch(Inputs());
    const CliResult r = RunCli(Command(name, out));
    EXPECT_EQ(r.exit_code, 0) << r.err;
    EXPECT_EQ(watch.Events(), std::vector<std::string>{}) << "an input was opened for writing";
    for (size_t i = 0; i < Inputs().size(); ++i) ExpectUnchanged(Inputs()[i], before[i]);
    expected.push_back(fs::path(out).filename().string());
    if (std::string(name) == "retarget") expected.push_back(fs::path(out).replace_extension(".cfg").filename().string());
    std::sort(expected.begin(), expected.end());
    EXPECT_EQ(ListDir(dir_.path()), expected) << "only the output may appear (no temp file)";
  }
}

TEST_F(OutputSafety, OutputEqualToAnInputIsRefused) {
  for (const char* name : kWriters) {
    for (const std::string& input : InputsOf(name)) ExpectRefused(name, input, input);
  }
}

TEST_F(OutputSafety, OutputNamingAnInputByAnotherPathIsRefused) {
  const std::string sub = dir_.File("sub");
  fs::create_directory(sub);
  for (const char* name : kWriters) {
    for (const std::string& input : InputsOf(name)) {
      const std::string file = fs::path(input).filename().string();
      // dir/sub/../file
      ExpectRefused(name, input, sub + "/../" + file);
      // a symlink and a hard link to the input
      const std::string sym = dir_.File("sym_" + file), hard = dir_.File("hard_" + file);
      fs::create_symlink(input, sym);
      fs::create_hard_link(input, hard);
      ExpectRefused(name, input, sym);
      ExpectRefused(name, input, hard);
      fs::remove(sym);
      fs::remove(hard);
    }
  }
}

TEST_F(OutputSafety, DefaultCleanOutputIsBesideTheInput) {
  // `clean IN.bvh` writes IN.new.bvh and leaves IN alone.
  const FileState before = Snapshot(src_);
  const CliResult r = RunCli({"clean", src_});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  ExpectUnchanged(src_, before);
  EXPECT_TRUE(FileExists(dir_.File("walk.new.bvh")));
}

TEST_F(OutputSafety, FailureAfterTheTemporaryFileExistsLeavesNothing) {
  // -o naming an existing folder (with the right extension, so no early check stops it):
  // the temporary file is created beside it and written, then the rename onto a folder
  // fails. Neither the temp nor anything else may remain; for retarget that includes the
  // OUT.cfg it writes beside OUT (both or neither).
  for (const char* name : kWriters) {
    SCOPED_TRACE(name);
    TempDir out_dir;
    const std::string folder = out_dir.File("occupied" + fs::path(OutputName(name)).extension().string());
    fs::create_directory(folder);
    const std::vector<std::string> inputs_listing = ListDir(dir_.path());
    const CliResult r = RunCli(Command(name, folder));
    EXPECT_EQ(r.exit_code, 2) << r.err;
    EXPECT_EQ(ListDir(out_dir.path()), std::vector<std::string>{fs::path(folder).filename().string()});
    EXPECT_TRUE(fs::is_empty(folder));
    EXPECT_EQ(ListDir(dir_.path()), inputs_listing);
  }
}

TEST_F(OutputSafety, OutputInAMissingFolderFailsCleanly) {
  for (const char* name : kWriters) {
    SCOPED_TRACE(name);
    const std::vector<std::string> listing = ListDir(dir_.path());
    const CliResult r = RunCli(Command(name, dir_.File("no/such/folder/" + OutputName(name))));
    EXPECT_EQ(r.exit_code, 2) << r.err;
    EXPECT_NE(r.err.find("no/such/folder"), std::string::npos) << r.err;
    EXPECT_EQ(ListDir(dir_.path()), listing);
  }
}

}  // namespace
}  // namespace bvhfit::testing
