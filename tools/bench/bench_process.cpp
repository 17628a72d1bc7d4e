#include <fcntl.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include "tools/bench/bench.h"

namespace bvhfit::bench {

ProcessRun RunProcess(const std::vector<std::string>& argv) {
  ProcessRun run;
  std::vector<char*> args;
  for (const std::string& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  const auto t0 = std::chrono::steady_clock::now();
  const pid_t child = ::fork();
  if (child < 0) return run;
  if (child == 0) {
    // The figures are the command's work, not the terminal's: output goes nowhere.
    const int null = ::open("/dev/null", O_WRONLY);
    if (null >= 0) {
      ::dup2(null, 1);
      ::dup2(null, 2);
    }
    ::execvp(args[0], args.data());
    ::_exit(127);
  }
  int status = 0;
  struct rusage usage {};
  if (::wait4(child, &status, 0, &usage) != child) return run;
  run.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  auto seconds = [](const timeval& t) { return static_cast<double>(t.tv_sec) + 1e-6 * static_cast<double>(t.tv_usec); };
  run.cpu_s = seconds(usage.ru_utime) + seconds(usage.ru_stime);
  run.peak_rss_bytes = 1024.0 * static_cast<double>(usage.ru_maxrss);  // Linux: kilobytes
  run.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return run;
}

ProcessRun BestOf(int reps, const std::vector<std::string>& argv) {
  ProcessRun best;
  for (int r = 0; r < reps; ++r) {
    const ProcessRun run = RunProcess(argv);
    if (r == 0 || (run.exit_code == 0 && run.cpu_s < best.cpu_s)) best = run;
  }
  return best;
}

std::string SiblingBinary(const std::string& name) {
  std::error_code ec;
  const std::filesystem::path exe = std::filesystem::read_symlink("/proc/self/exe", ec);
  return ec ? name : (exe.parent_path() / name).string();
}

std::string FindOnPath(const std::string& name) {
  const char* path = std::getenv("PATH");
  if (!path) return "";
  std::string dirs = path;
  size_t start = 0;
  while (start <= dirs.size()) {
    const size_t stop = std::min(dirs.find(':', start), dirs.size());
    const std::string candidate = dirs.substr(start, stop - start) + "/" + name;
    if (stop > start && ::access(candidate.c_str(), X_OK) == 0) return candidate;
    start = stop + 1;
  }
  return "";
}

}  // namespace bvhfit::bench
