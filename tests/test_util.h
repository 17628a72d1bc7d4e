// Helpers shared by the tests: real data paths (injected by CMake), temp folders, running
// the CLI, and rotation comparisons that treat q and -q as equal.
#pragma once

#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "src/conventions.h"

namespace bvhfit::testing {

// ../shared/datasets/<relative>. Tests that need it call RequireSharedDatasets() first.
std::string SharedDataset(const std::string& relative);
// Every *.bvh under ../shared/datasets/bvh, sorted.
std::vector<std::string> AllSharedBvhFiles();
// The project's source tree (for datasets/ and tests/ fixtures).
std::string SourcePath(const std::string& relative);

// A fresh empty folder under the system temp dir, removed by the destructor.
class TempDir {
 public:
  TempDir();
  ~TempDir();
  const std::string& path() const { return path_; }
  std::string File(const std::string& name) const { return path_ + "/" + name; }

 private:
  std::string path_;
};

struct CliResult {
  int exit_code = -1;
  std::string out;  // stdout
  std::string err;  // stderr
};
// Runs `command` through /bin/sh; stdout, and *exit_code (-1 when it did not exit).
std::string RunShell(const std::string& command, int* exit_code);
// Runs build/bin/bvhfit with `args` (each passed as one argument, no shell parsing).
CliResult RunCli(const std::vector<std::string>& args);
// The path of build/bin/bvhfit (for tests that start it in the background).
std::string CliPath();

bool FileExists(const std::string& path);
// Base64 (RFC 4648, as in glTF data: uris): the bytes; stops at '=' or a foreign byte.
std::string DecodeBase64(const std::string& text);
std::string ReadFile(const std::string& path);
void WriteFile(const std::string& path, const std::string& contents);

::testing::AssertionResult QuatNear(const Quat& a, const Quat& b, double tolerance_rad);

}  // namespace bvhfit::testing

#define EXPECT_QUAT_NEAR(a, b, tol) EXPECT_TRUE(::bvhfit::testing::QuatNear((a), (b), (tol)))
