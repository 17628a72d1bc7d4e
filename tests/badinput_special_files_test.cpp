// Inputs that are not regular files (issue 15, items 3-5, 18): a directory, a device, a FIFO
// or a link loop under an input's name is refused with exit 2 before a byte is read (a
// device would be read without end, a FIFO would block forever). And outputs: a command's
// outputs succeed or fail together (item 11), and a failed write says why (item 18).
#include <signal.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "src/io.h"
#include "tests/badinput_util.h"
#include "tests/test_util.h"

namespace bvhfit::testing {
namespace {

namespace fs = std::filesystem;

const char* kRobot = "gltf/quaternius_cc0/RobotExpressive_robot.glb";
const char* kClip = "bvh/biovision_classic/example1.bvh";

// Every command that reads a BVH source, with the bad path in the source's place.
std::vector<std::vector<std::string>> SourceCommands(const std::string& bad, const TempDir& dir) {
  const std::string rig = SharedDataset(kRobot);
  return {{"info", bad},
          {"clean", bad, "-o", dir.File("clean.bvh")},
          {"crop", bad, "--frames", "0:1", "-o", dir.File("crop.bvh")},
          {"map", bad, rig},
          {"solve", bad, rig, "-o", dir.File("out.cfg")},
          {"retarget", bad, rig, "-o", dir.File("out.glb")}};
}

void ExpectRefusedEverywhere(const std::string& bad, const std::string& what, const TempDir& out_dir) {
  for (const std::vector<std::string>& args : SourceCommands(bad, out_dir)) {
    const CliResult r = RunCli(args);
    ExpectBadInput(r, bad, 0, 0, args[0] == "info", args[0] + " on " + bad);
    EXPECT_NE(r.err.find(what), std::string::npos) << args[0] << ": " << r.err;
  }
  EXPECT_TRUE(ListDir(out_dir.path()).empty()) << "an output or temp file was left";
}

TEST(BadInputSpecialFiles, DirectoryNamedLikeABvhIsRefused) {
  TempDir in, out;
  const std::string bad = in.File("x.bvh");
  fs::create_directory(bad);
  ExpectRefusedEverywhere(bad, "is a directory", out);
}

TEST(BadInputSpecialFiles, DevicesBehindInputNamesAreNeverRead) {
  TempDir in, out;
  for (const char* device : {"/dev/zero", "/dev/urandom"}) {
    if (!fs::exists(device)) continue;
    const std::string bvh = in.File("zero.bvh");
    fs::remove(bvh);
    fs::create_symlink(device, bvh);
    ExpectRefusedEverywhere(bvh, "is a device", out);
    // The same device as a rig and as a cfg.
    for (const char* ext : {".gltf", ".glb"}) {
      const std::string rig = in.File(std::string("zero") + ext);
      fs::remove(rig);
      fs::create_symlink(device, rig);
      ExpectBadInput(RunCli({"info", rig}), rig, 0, 0, true, rig);
    }
    const std::string cfg = in.File("zero.cfg");
    fs::remove(cfg);
    fs::create_symlink(device, cfg);
    const CliResult apply =
        RunCli({"apply", SharedDataset(kClip), SharedDataset(kRobot), "--cfg", cfg, "-o", out.File("a.glb")});
    ExpectBadInput(apply, cfg, 0, 0, false, "apply --cfg " + cfg);
    const CliResult check = RunCli({"check", SharedDataset(kClip), SharedDataset(kRobot), "--cfg", cfg});
    EXPECT_EQ(check.exit_code, 2) << check.err;
    EXPECT_TRUE(ListDir(out.path()).empty());
  }
}

TEST(BadInputSpecialFiles, FifoNamedLikeABvhDoesNotBlock) {
  TempDir in, out;
  const std::string bad = in.File("pipe.bvh");
  ASSERT_EQ(::mkfifo(bad.c_str(), 0600), 0);
  // Nobody ever writes to the FIFO: a reader that opened it would wait forever.
  ExpectRefusedEverywhere(bad, "FIFO", out);
}

TEST(BadInputSpecialFiles, LinkLoopIsCalledALoop) {
  TempDir in, out;
  fs::create_symlink(in.File("b.bvh"), in.File("a.bvh"));
  fs::create_symlink(in.File("a.bvh"), in.File("b.bvh"));
  ExpectRefusedEverywhere(in.File("a.bvh"), "loop of symbolic links", out);
}

TEST(BadInputSpecialFiles, RetargetOutputsSucceedOrFailTogether) {
  TempDir out;
  // OUT.cfg cannot be written (a directory has its name): OUT.glb must not appear either.
  fs::create_directory(out.File("walk.cfg"));
  const CliResult r = RunCli({"retarget", SharedDataset(kClip), SharedDataset(kRobot), "-o", out.File("walk.glb")});
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_NE(r.err.find("walk.cfg"), std::string::npos) << r.err;
  EXPECT_EQ(ListDir(out.path()), std::vector<std::string>{"walk.cfg"});
  // The same with --report naming a directory.
  fs::create_directory(out.File("report.json"));
  const CliResult s = RunCli({"retarget", SharedDataset(kClip), SharedDataset(kRobot), "-o", out.File("run.glb"),
                              "--report", out.File("report.json")});
  EXPECT_EQ(s.exit_code, 2) << s.err;
  EXPECT_EQ(ListDir(out.path()), (std::vector<std::string>{"report.json", "walk.cfg"}));
  // And solve with an unwritable report: no cfg.
  const CliResult t = RunCli({"solve", SharedDataset(kClip), SharedDataset(kRobot), "-o", out.File("solo.cfg"),
                              "--report", out.File("report.json")});
  EXPECT_EQ(t.exit_code, 2) << t.err;
  EXPECT_EQ(ListDir(out.path()), (std::vector<std::string>{"report.json", "walk.cfg"}));
}

// The demo rig with its buffer in a separate file named `buffer_name` (item 9: a command
// must not write an output over a file the rig is made of).
std::string RigWithExternalBuffer(const TempDir& dir, const std::string& buffer_name) {
  nlohmann::json rig = nlohmann::json::parse(ReadFile(SourcePath("datasets/demo_rig.gltf")));
  const std::string uri = rig["buffers"][0]["uri"];
  WriteFile(dir.File(buffer_name), DecodeBase64(uri.substr(uri.find(',') + 1)));
  rig["buffers"][0]["uri"] = buffer_name;
  WriteFile(dir.File("rig.gltf"), rig.dump());
  return dir.File("rig.gltf");
}

TEST(BadInputSpecialFiles, OutputsNeverReplaceTheRigsBufferFiles) {
  const std::string walk = SourcePath("datasets/walk_cmu31.bvh");
  {
    TempDir dir;
    const std::string rig = RigWithExternalBuffer(dir, "out.cfg");
    const std::string before = ReadFile(dir.File("out.cfg"));
    ASSERT_EQ(RunCli({"info", rig}).exit_code, 0) << "the rig with its external buffer must load";
    const CliResult r = RunCli({"retarget", walk, rig, "-o", dir.File("out.glb")});
    EXPECT_EQ(r.exit_code, 2) << r.err;
    EXPECT_NE(r.err.find("out.cfg"), std::string::npos) << r.err;
    EXPECT_EQ(ReadFile(dir.File("out.cfg")), before) << "the rig's buffer was overwritten";
    EXPECT_EQ(ListDir(dir.path()), (std::vector<std::string>{"out.cfg", "rig.gltf"}));
  }
  {
    TempDir dir;
    const std::string rig = RigWithExternalBuffer(dir, "pic.png");
    const std::string before = ReadFile(dir.File("pic.png"));
    const CliResult solve = RunCli({"solve", walk, rig, "-o", dir.File("walk.cfg"), "--report", dir.File("pic.png")});
    EXPECT_EQ(solve.exit_code, 2) << solve.err;
    ASSERT_EQ(RunCli({"solve", walk, rig, "-o", dir.File("walk.cfg")}).exit_code, 0);
    const CliResult render = RunCli({"render", walk, rig, "--cfg", dir.File("walk.cfg"), "-o", dir.File("pic.png")});
    EXPECT_EQ(render.exit_code, 2) << render.err;
    const CliResult check = RunCli({"check", walk, rig, "--cfg", dir.File("walk.cfg"), "--picture", dir.File("pic.png")});
    EXPECT_EQ(check.exit_code, 2) << check.err;
    const CliResult apply = RunCli({"apply", walk, rig, "--cfg", dir.File("walk.cfg"), "-o", dir.File("pic.png")});
    EXPECT_EQ(apply.exit_code, 2) << apply.err;
    EXPECT_EQ(ReadFile(dir.File("pic.png")), before) << "the rig's buffer was overwritten";
  }
}

// A write that fails says why. RLIMIT_FSIZE makes the kernel refuse a write past the limit
// with EFBIG (SIGXFSZ ignored), as a full disk refuses one with ENOSPC.
TEST(BadInputSpecialFiles, FailedWriteNamesTheReason) {
  TempDir out;
  const std::string path = out.File("big.bin");
  const pid_t child = ::fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    ::signal(SIGXFSZ, SIG_IGN);
    struct rlimit limit = {4096, 4096};
    ::setrlimit(RLIMIT_FSIZE, &limit);
    const Status s = WriteFileAtomic(path, std::string(1 << 20, 'x'));
    const bool says_why = !s.ok() && s.message().find("File too large") != std::string::npos &&
                          s.message().find(path) != std::string::npos;
    ::_exit(says_why ? 0 : 1);
  }
  int status = 0;
  ASSERT_EQ(::waitpid(child, &status, 0), child);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 0) << "the write error must name the file and the reason (EFBIG)";
  EXPECT_TRUE(ListDir(out.path()).empty()) << "the temporary file must be removed";
}

}  // namespace
}  // namespace bvhfit::testing
