// File I/O with the project's safety rules: inputs are only read; outputs are written
// to a temporary file beside the destination and renamed into place on Commit, so an
// interrupted run never leaves a half-written file.
#pragma once

#include <cstdio>
#include <string>
#include <vector>

#include "src/status.h"

namespace bvhfit {

Status ReadFileToString(const std::string& path, std::string* out);

// True when both paths name the same existing file (or the same normalised path).
bool SameFile(const std::string& a, const std::string& b);

// Refuses an output path that names one of the inputs.
Status CheckOutputNotInput(const std::string& output, const std::vector<std::string>& inputs);

class AtomicFile {
 public:
  AtomicFile() = default;
  AtomicFile(const AtomicFile&) = delete;
  AtomicFile& operator=(const AtomicFile&) = delete;
  ~AtomicFile();  // removes the temporary file if Commit was not reached

  Status Open(const std::string& path);
  std::FILE* stream() { return file_; }
  // Flushes, fsyncs, closes and renames the temporary file onto the destination.
  Status Commit();

 private:
  std::string path_;
  std::string temp_path_;
  std::FILE* file_ = nullptr;
  int temp_slot_ = -1;  // src/temp_registry.h
};

// Whole-buffer convenience over AtomicFile.
Status WriteFileAtomic(const std::string& path, const std::string& contents);

}  // namespace bvhfit
