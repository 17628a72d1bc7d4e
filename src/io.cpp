#include "src/io.h"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <random>

#include <fmt/format.h>

#include "src/temp_registry.h"

namespace bvhfit {
namespace fs = std::filesystem;

Status ReadFileToString(const std::string& path, std::string* out) {
  std::error_code ec;
  if (fs::is_directory(path, ec)) return Status::Error(fmt::format("{}: is a directory, expected a file", path));
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (!f) return Status::Error(fmt::format("{}: cannot open for reading: {}", path, std::strerror(errno)));
  out->clear();
  char buffer[1 << 16];
  size_t n;
  while ((n = std::fread(buffer, 1, sizeof buffer, f)) > 0) out->append(buffer, n);
  const bool failed = std::ferror(f);
  std::fclose(f);
  if (failed) return Status::Error(fmt::format("{}: read error", path));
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
  if (file_) {
    std::fclose(file_);
    std::remove(temp_path_.c_str());
  }
  UnregisterTempFile(temp_slot_);
}

Status AtomicFile::Open(const std::string& path) {
  path_ = path;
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

Status AtomicFile::Commit() {
  if (!file_) return Status::Error(fmt::format("{}: output was not opened", path_));
  bool failed = std::fflush(file_) != 0 || std::ferror(file_);
  if (!failed) failed = ::fsync(::fileno(file_)) != 0;
  failed = (std::fclose(file_) != 0) || failed;
  file_ = nullptr;
  struct Forget {  // the temporary is renamed or removed below, whichever way Commit returns
    int& slot;
    ~Forget() { UnregisterTempFile(slot); slot = -1; }
  } forget{temp_slot_};
  if (failed) {
    std::remove(temp_path_.c_str());
    return Status::Error(fmt::format("{}: write failed: {}", path_, std::strerror(errno)));
  }
  if (std::rename(temp_path_.c_str(), path_.c_str()) != 0) {
    const std::string why = std::strerror(errno);
    std::remove(temp_path_.c_str());
    return Status::Error(fmt::format("{}: cannot rename output into place: {}", path_, why));
  }
  return Status::Ok();
}

Status WriteFileAtomic(const std::string& path, const std::string& contents) {
  AtomicFile file;
  if (Status s = file.Open(path); !s) return s;
  if (!contents.empty() && std::fwrite(contents.data(), 1, contents.size(), file.stream()) != contents.size()) {
    return Status::Error(fmt::format("{}: write failed", path));
  }
  return file.Commit();
}

}  // namespace bvhfit
