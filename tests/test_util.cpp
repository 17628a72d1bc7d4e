#include "tests/test_util.h"

#include <fcntl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>

namespace bvhfit::testing {
namespace fs = std::filesystem;

std::string SharedDataset(const std::string& relative) { return std::string(BVHFIT_SHARED_DATASETS) + "/" + relative; }

std::vector<std::string> AllSharedBvhFiles() {
  std::vector<std::string> out;
  const fs::path root = SharedDataset("bvh");
  if (!fs::exists(root)) return out;
  for (const auto& entry : fs::recursive_directory_iterator(root)) {
    if (entry.is_regular_file() && entry.path().extension() == ".bvh") out.push_back(entry.path().string());
  }
  std::sort(out.begin(), out.end());
  return out;
}

std::string SourcePath(const std::string& relative) { return std::string(BVHFIT_SOURCE_DIR) + "/" + relative; }

TempDir::TempDir() {
  std::random_device rd;
  const fs::path p = fs::temp_directory_path() / ("bvhfit_test_" + std::to_string(rd()) + std::to_string(::getpid()));
  fs::create_directories(p);
  path_ = p.string();
}

TempDir::~TempDir() {
  std::error_code ec;
  fs::remove_all(path_, ec);
}

static std::string Slurp(int fd) {
  std::string s;
  char buf[4096];
  ssize_t n;
  while ((n = ::read(fd, buf, sizeof buf)) > 0) s.append(buf, static_cast<size_t>(n));
  return s;
}

std::string CliPath() { return BVHFIT_CLI; }

CliResult RunCli(const std::vector<std::string>& args) {
  CliResult result;
  char out_template[] = "/tmp/bvhfit_cli_outXXXXXX";
  char err_template[] = "/tmp/bvhfit_cli_errXXXXXX";
  const int out_fd = ::mkstemp(out_template);
  const int err_fd = ::mkstemp(err_template);
  const pid_t pid = ::fork();
  if (pid == 0) {
    ::dup2(out_fd, 1);
    ::dup2(err_fd, 2);
    const int null_fd = ::open("/dev/null", O_RDONLY);
    ::dup2(null_fd, 0);
    std::vector<char*> argv;
    std::string cli = BVHFIT_CLI;
    argv.push_back(cli.data());
    std::vector<std::string> copies = args;
    for (std::string& a : copies) argv.push_back(a.data());
    argv.push_back(nullptr);
    ::execv(cli.c_str(), argv.data());
    ::_exit(127);
  }
  int status = 0;
  ::waitpid(pid, &status, 0);
  result.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  ::lseek(out_fd, 0, SEEK_SET);
  ::lseek(err_fd, 0, SEEK_SET);
  result.out = Slurp(out_fd);
  result.err = Slurp(err_fd);
  ::close(out_fd);
  ::close(err_fd);
  ::unlink(out_template);
  ::unlink(err_template);
  return result;
}

bool FileExists(const std::string& path) { return fs::exists(path); }

std::string ReadFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

void WriteFile(const std::string& path, const std::string& contents) {
  std::ofstream out(path, std::ios::binary);
  out << contents;
}

::testing::AssertionResult QuatNear(const Quat& a, const Quat& b, double tolerance_rad) {
  const double angle = AngleBetween(a, b);
  if (angle <= tolerance_rad) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << "rotations differ by " << RadToDeg(angle) << " deg (tolerance "
                                       << RadToDeg(tolerance_rad) << " deg): a=(w " << a.w() << ", " << a.x() << ", "
                                       << a.y() << ", " << a.z() << ") b=(w " << b.w() << ", " << b.x() << ", "
                                       << b.y() << ", " << b.z() << ")";
}

std::string RunShell(const std::string& command, int* exit_code) {
  std::string out;
  *exit_code = -1;
  std::FILE* p = ::popen(command.c_str(), "r");
  if (!p) return out;
  char buf[4096];
  size_t n;
  while ((n = std::fread(buf, 1, sizeof buf, p)) > 0) out.append(buf, n);
  const int status = ::pclose(p);
  *exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return out;
}

std::string DecodeBase64(const std::string& text) {
  static const char kAlphabet[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  unsigned bits = 0, value = 0;
  for (char c : text) {
    const char* p = c == '\0' ? nullptr : std::strchr(kAlphabet, c);
    if (!p) break;
    value = ((value << 6) | static_cast<unsigned>(p - kAlphabet)) & 0xFFFFu;  // only the bits not yet written
    bits += 6;
    if (bits >= 8) {
      bits -= 8;
      out.push_back(static_cast<char>((value >> bits) & 0xFFu));
    }
  }
  return out;
}

}  // namespace bvhfit::testing
