// File I/O with the project's safety rules: inputs are only read; outputs are written
// to a temporary file beside the destination and renamed into place on Commit, so an
// interrupted run never leaves a half-written file.
#pragma once

#include <cstdio>
#include <memory>
#include <string_view>
#include <string>
#include <vector>

#include "src/status.h"

namespace bvhfit {

// Inputs are regular files only (links followed): a directory, FIFO, socket or device
// (/dev/zero, /dev/urandom) is refused before a byte is read, so no input can hang a run or
// read without end. A read takes exactly the size the file had when it was opened.
Status CheckInputFile(const std::string& path);
Status ReadFileToString(const std::string& path, std::string* out);

// The bytes of a whole input file in one allocation that is never zero-filled first
// (the parser reads every byte anyway; see issue 16's profile).
struct FileBytes {
  std::unique_ptr<char[]> data;
  size_t size = 0;
  std::string_view view() const { return std::string_view(data.get(), size); }
};
Status ReadFileBytes(const std::string& path, FileBytes* out);
// A regular input file read front to back in pieces, bounded by its size at open.
class InputStream {
 public:
  InputStream() = default;
  InputStream(const InputStream&) = delete;
  InputStream& operator=(const InputStream&) = delete;
  ~InputStream();
  Status Open(const std::string& path);
  // Appends up to max_bytes to *out; at_eof() once the size at open has been read.
  Status ReadMore(size_t max_bytes, std::string* out);
  bool at_eof() const { return done_ == size_; }
  size_t size() const { return size_; }

 private:
  std::string path_;
  int fd_ = -1;
  size_t size_ = 0;
  size_t done_ = 0;
};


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
  // false: Finish does not fsync; the caller makes the data durable itself before it
  // relies on it (batch: one syncfs for a group of outputs). The rename stays atomic.
  void set_sync(bool sync) { sync_ = sync; }
  // Flushes, fsyncs, closes and renames the temporary file onto the destination.
  Status Commit() {
    if (Status s = Finish(); !s) return s;
    return Publish();
  }
  // The two halves of Commit, for commands whose outputs succeed or fail together:
  // Finish every output (data durable under its temporary name), then Publish each.
  Status Finish();
  Status Publish();

 private:
  std::string path_;
  std::string temp_path_;
  std::FILE* file_ = nullptr;
  bool finished_ = false;  // closed, temporary file still to be renamed
  bool sync_ = true;
  int temp_slot_ = -1;  // src/temp_registry.h
};

// Whole-buffer convenience over AtomicFile.
Status WriteFileAtomic(const std::string& path, const std::string& contents);
// Open + write + Finish: the caller publishes it once every output of the command is ready.
Status StageFileAtomic(const std::string& path, const std::string& contents, AtomicFile* file);

// "write failed: No space left on device" from errno after a failed write or close.
std::string WriteFailure(const std::string& path);

}  // namespace bvhfit
