// Shared checks for the bad-input corpus tests (tests/badinput_*_test.cpp): what "a clear
// error" means for the CLI, and a way to keep the generated corpus for measurement.
//
// The contract every bad input must meet, through the real CLI:
//   - exit code 2 (not a crash signal, not 0, not 1);
//   - stderr is one short "bvhfit: <file>[:line[:column]]: what" message naming the file,
//     and the line when the test knows where the fault is;
//   - stdout stays empty for `info` (no partial listing before the error);
//   - the folder holding the inputs gains no file (no output, no leftover temp file).
// Peak memory and time per input are measured outside the tests with
// tools/fuzz/badinput_measure.sh, from a corpus kept by setting
// BVHFIT_BADINPUT_KEEP=/some/folder when running the test.
#pragma once

#include <sys/resource.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <regex>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "tests/test_util.h"

namespace bvhfit::testing {

inline std::vector<std::string> ListDir(const std::string& dir) {
  std::vector<std::string> names;
  for (const auto& entry : std::filesystem::directory_iterator(dir)) names.push_back(entry.path().filename().string());
  std::sort(names.begin(), names.end());
  return names;
}

inline std::string Escape(const std::string& s) {
  static const std::regex special(R"([.^$|()\[\]{}*+?\\])");
  return std::regex_replace(s, special, R"(\$&)");
}

// The line number the message gives right after `path:`, or -1 when it names none.
inline int MessageLine(const std::string& err, const std::string& path) {
  std::smatch m;
  if (std::regex_search(err, m, std::regex(Escape(path) + ":([0-9]+)(:[0-9]+)?:"))) return std::stoi(m[1]);
  return -1;
}

// Checks the bad-input contract on one CLI run. The message must name a line in
// [line_lo, line_hi] (both 0: naming the file is enough, as for binary formats).
inline void ExpectBadInput(const CliResult& r, const std::string& path, int line_lo, int line_hi, bool stdout_empty,
                           const std::string& what) {
  SCOPED_TRACE(what);
  EXPECT_EQ(r.exit_code, 2) << "stderr: " << r.err.substr(0, 500);
  EXPECT_EQ(r.err.rfind("bvhfit: ", 0), 0u) << "stderr: " << r.err.substr(0, 500);
  EXPECT_NE(r.err.find(path), std::string::npos) << "the message must name the file; stderr: " << r.err.substr(0, 500);
  // A clear message is short: it must not echo a binary file or megabytes of input.
  EXPECT_LT(r.err.size(), 2000u) << r.err.substr(0, 500);
  EXPECT_EQ(r.err.find("Sanitizer"), std::string::npos) << r.err.substr(0, 2000);
  // Input bytes quoted in a message must be escaped: a control byte from a file (ESC
  // sequences) would otherwise reach the user's terminal.
  const auto control = std::find_if(r.err.begin(), r.err.end(), [](char c) {
    const unsigned char u = static_cast<unsigned char>(c);
    return (u < 0x20 && c != '\n' && c != '\t') || u == 0x7F;
  });
  EXPECT_TRUE(control == r.err.end()) << "raw control byte 0x" << std::hex
                                      << (control == r.err.end() ? 0 : static_cast<unsigned char>(*control) + 0)
                                      << " in stderr";
  if (stdout_empty) {
    EXPECT_EQ(r.out, "") << "partial output on stdout";
  }
  if (line_lo > 0 || line_hi > 0) {
    const int got = MessageLine(r.err, path);
    EXPECT_GE(got, line_lo) << "expected a line in [" << line_lo << ", " << line_hi << "]; stderr: " << r.err;
    EXPECT_LE(got, line_hi) << "expected a line in [" << line_lo << ", " << line_hi << "]; stderr: " << r.err;
  }
}

// When BVHFIT_BADINPUT_KEEP names a folder, copies the input there and appends one line
// to its manifest.tsv: the CLI arguments (tab separated) with "{}" where the copy goes.
inline void KeepForMeasurement(const std::string& path, const std::vector<std::string>& args_with_placeholder) {
  const char* keep = std::getenv("BVHFIT_BADINPUT_KEEP");
  if (!keep || !*keep) return;
  namespace fs = std::filesystem;
  fs::create_directories(keep);
  const std::string copy = std::string(keep) + "/" + fs::path(path).filename().string();
  fs::copy_file(path, copy, fs::copy_options::overwrite_existing);
  std::ofstream manifest(std::string(keep) + "/manifest.tsv", std::ios::app);
  for (size_t i = 0; i < args_with_placeholder.size(); ++i) {
    manifest << (i ? "\t" : "") << (args_with_placeholder[i] == "{}" ? copy : args_with_placeholder[i]);
  }
  manifest << "\n";
}

// Largest peak RSS (MiB) of any child this process has waited for. The bound is a tripwire
// for a reader that trusts a declared size (10^9 frames, 10^8 channels); the measured
// numbers are in the report. Sanitizer builds use far more memory by design: skip there.
inline bool SanitizerBuild() {
#if defined(__SANITIZE_ADDRESS__)
  return true;
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
  return true;
#endif
#endif
  return false;
}
inline double MaxChildRssMiB() {
  rusage usage{};
  getrusage(RUSAGE_CHILDREN, &usage);
  return usage.ru_maxrss / 1024.0;  // ru_maxrss is in KiB on Linux
}
constexpr double kBadInputRssBoundMiB = 256.0;

}  // namespace bvhfit::testing
