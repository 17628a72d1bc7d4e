#include "src/io.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <new>
#include <random>

#include <fmt/format.h>

#include "src/temp_registry.h"

namespace bvhfit {
namespace fs = std::filesystem;

namespace {

// What a non-regular file is, for the message.
const char* FileKind(mode_t mode) {
  if (S_ISDIR(mode)) return "a directory";
  if (S_ISFIFO(mode)) return "a FIFO (named pipe)";
  if (S_ISCHR(mode) || S_ISBLK(mode)) return "a device";
  if (S_ISSOCK(mode)) return "a socket";
  return "not a regular file";
}

std::string OpenFailure(const std::string& path, int error) {
  if (error == ENOENT) return fmt::format("{}: no such file", path);
  if (error == ELOOP) return fmt::format("{}: cannot open: a loop of symbolic links", path);
  return fmt::format("{}: cannot open for reading: {}", path, std::strerror(error));
}

// Opens a regular input file; *size is its size at that moment. stat() first, so a device
// or FIFO is never opened (opening one can block or have side effects); fstat() again after
// the open, so a swap between the two calls is caught too.
Status OpenRegularInput(const std::string& path, int* fd_out, size_t* size) {
  struct stat st;
  if (::stat(path.c_str(), &st) != 0) return Status::Error(OpenFailure(path, errno));
  if (!S_ISREG(st.st_mode)) {
    return Status::Error(fmt::format("{}: is {}, expected a regular file", path, FileKind(st.st_mode)));
  }
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NONBLOCK | O_NOCTTY);
  if (fd < 0) return Status::Error(OpenFailure(path, errno));
  if (::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
    ::close(fd);
    return Status::Error(fmt::format("{}: changed while being opened; expected a regular file", path));
  }
  *fd_out = fd;
  *size = static_cast<size_t>(st.st_size);
  return Status::Ok();
}

// Reads exactly `size` bytes (the size at open); a file that shrank meanwhile is an error.
Status ReadExactly(const std::string& path, int fd, char* data, size_t size) {
  size_t done = 0;
  while (done < size) {
    const ssize_t n = ::read(fd, data + done, size - done);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) return Status::Error(fmt::format("{}: read error: {}", path, std::strerror(errno)));
    if (n == 0) return Status::Error(fmt::format("{}: the file shrank while it was read", path));
    done += static_cast<size_t>(n);
  }
  return Status::Ok();
}

}  // namespace

Status CheckInputFile(const std::string& path) {
  int fd = -1;
  size_t size = 0;
  if (Status s = OpenRegularInput(path, &fd, &size); !s) return s;
  ::close(fd);
  return Status::Ok();
}

Status ReadFileToString(const std::string& path, std::string* out) {
  int fd = -1;
  size_t size = 0;
  if (Status s = OpenRegularInput(path, &fd, &size); !s) return s;
  out->resize(size);
  Status s = ReadExactly(path, fd, out->data(), size);
  ::close(fd);
  if (!s) out->clear();
  return s;
}

Status ReadFileBytes(const std::string& path, FileBytes* out) {
  int fd = -1;
  size_t size = 0;
  if (Status s = OpenRegularInput(path, &fd, &size); !s) return s;
  out->data.reset(new (std::nothrow) char[size > 0 ? size : 1]);
  out->size = 0;
  if (!out->data) {
    ::close(fd);
    return Status::Error(fmt::format("{}: not enough memory to read {} bytes", path, size));
  }
  Status s = ReadExactly(path, fd, out->data.get(), size);
  ::close(fd);
  if (s) out->size = size;
  return s;
}

InputStream::~InputStream() {
  if (fd_ >= 0) ::close(fd_);
}

Status InputStream::Open(const std::string& path) {
  path_ = path;
  return OpenRegularInput(path, &fd_, &size_);
}

Status InputStream::ReadMore(size_t max_bytes, std::string* out) {
  const size_t n = std::min(max_bytes, size_ - done_);
  const size_t old_size = out->size();
  out->resize(old_size + n);
  if (Status s = ReadExactly(path_, fd_, out->data() + old_size, n); !s) return s;
  done_ += n;
  return Status::Ok();
}

bool SameFile(const std::string& a, const std::string& b) {
  std::error_code ec;
  if (fs::exists(a, ec) && fs::exists(b, ec)) return fs::equivalent(a, b, ec);
  return fs::weakly_canonical(a, ec) == fs::weakly_canonical(b, ec);
}

Status CheckOutputNotInput(const std::string& output, const std::vector<std::string>& inputs) {
  for (const std::string& input : inputs) {
    if (SameFile(output, input)) {
      return Status::Error(fmt::format("{}: output would overwrite the input {}; choose another -o", output, input));
    }
  }
  return Status::Ok();
}

AtomicFile::~AtomicFile() {
  if (file_) std::fclose(file_);
  if (file_ || finished_) std::remove(temp_path_.c_str());
  UnregisterTempFile(temp_slot_);
}

std::string WriteFailure(const std::string& path) {
  const int error = errno;
  if (error == 0) return fmt::format("{}: write failed", path);
  return fmt::format("{}: write failed: {}", path, std::strerror(error));
}

Status AtomicFile::Open(const std::string& path) {
  path_ = path;
  // Renaming onto a directory fails only at the end, after the work is done: refuse it now.
  struct stat st;
  if (::stat(path.c_str(), &st) == 0 && !S_ISREG(st.st_mode)) {
    return Status::Error(fmt::format("{}: cannot write the output there: it is {}", path, FileKind(st.st_mode)));
  }
  const fs::path p(path);
  const fs::path dir = p.has_parent_path() ? p.parent_path() : fs::path(".");
  std::random_device rd;
  for (int attempt = 0; attempt < 16; ++attempt) {
    temp_path_ = (dir / fmt::format(".{}.tmp{:08x}", p.filename().string(), rd())).string();
    // Registered before it exists, so a signal at any moment after the file appears removes
    // it (src/temp_registry.h); unlinking a name that is not there yet is harmless.
    temp_slot_ = RegisterTempFile(temp_path_);
    const int fd = ::open(temp_path_.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
    if (fd < 0) {
      const int open_errno = errno;
      UnregisterTempFile(temp_slot_);  // not ours (EEXIST) or not made
      temp_slot_ = -1;
      errno = open_errno;
    }
    if (fd >= 0) {
      file_ = ::fdopen(fd, "wb");
      if (!file_) {
        ::close(fd);
        std::remove(temp_path_.c_str());
        break;
      }
      return Status::Ok();
    }
    if (errno != EEXIST) break;
  }
  return Status::Error(fmt::format("{}: cannot create output: {}", path, std::strerror(errno)));
}

Status AtomicFile::Finish() {
  if (!file_) return Status::Error(fmt::format("{}: output was not opened", path_));
  errno = 0;
  bool failed = std::fflush(file_) != 0 || std::ferror(file_);
  if (!failed && sync_) failed = ::fsync(::fileno(file_)) != 0;
  const int error = errno;
  failed = (std::fclose(file_) != 0) || failed;
  file_ = nullptr;
  if (failed) {
    if (error != 0) errno = error;
    const std::string why = WriteFailure(path_);
    std::remove(temp_path_.c_str());
    UnregisterTempFile(temp_slot_);
    temp_slot_ = -1;
    return Status::Error(why);
  }
  finished_ = true;  // still registered: a signal before Publish removes it
  return Status::Ok();
}

Status AtomicFile::Publish() {
  if (!finished_) return Status::Error(fmt::format("{}: output was not finished", path_));
  finished_ = false;
  struct Forget {  // the temporary is renamed or removed below, whichever way this returns
    int& slot;
    ~Forget() { UnregisterTempFile(slot); slot = -1; }
  } forget{temp_slot_};
  if (std::rename(temp_path_.c_str(), path_.c_str()) != 0) {
    const std::string why = std::strerror(errno);
    std::remove(temp_path_.c_str());
    return Status::Error(fmt::format("{}: cannot rename output into place: {}", path_, why));
  }
  return Status::Ok();
}

Status StageFileAtomic(const std::string& path, const std::string& contents, AtomicFile* file) {
  if (Status s = file->Open(path); !s) return s;
  errno = 0;
  if (!contents.empty() && std::fwrite(contents.data(), 1, contents.size(), file->stream()) != contents.size()) {
    return Status::Error(WriteFailure(path));
  }
  return file->Finish();
}

Status WriteFileAtomic(const std::string& path, const std::string& contents) {
  AtomicFile file;
  if (Status s = StageFileAtomic(path, contents, &file); !s) return s;
  return file.Publish();
}

}  // namespace bvhfit
