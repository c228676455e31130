#include "io/atomic_file.hpp"

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <utility>

#include <fcntl.h>
#include <unistd.h>

#include <fmt/format.h>

#include "core/error.hpp"

namespace helica {

namespace {

// Two processes writing the same file (two runs given one folder, a sweep beside a study) must
// not share a temporary, or one renames the other's half-written bytes: the name carries the
// host and the process.
std::string temporary_name(const std::string& path) {
  char host[256] = {};
  if (::gethostname(host, sizeof host - 1) != 0) host[0] = '\0';
  for (char* c = host; *c; ++c) {
    if (*c == '/' || *c == '.') *c = '_';
  }
  return fmt::format("{}.{}.{}.tmp", path, host, static_cast<long>(::getpid()));
}

void sync_directory_of(const std::string& path) {
  std::filesystem::path dir = std::filesystem::path(path).parent_path();
  if (dir.empty()) dir = ".";
  const int fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0) return;  // a folder that cannot be opened for reading still holds the file
  ::fsync(fd);
  ::close(fd);
}

}  // namespace

void create_folder(const std::string& path) {
  if (path.empty()) throw IoError("an output folder was given as an empty path");
  std::error_code ec;
  std::filesystem::create_directories(path, ec);
  if (ec) throw IoError(fmt::format("{}: cannot create the folder: {}", path, ec.message()));
  if (!std::filesystem::is_directory(path, ec)) throw IoError(fmt::format("{}: cannot create the folder: a file is there", path));
}

void write_file_atomic(const std::string& path, std::string_view contents, Durability durability) {
  AtomicFileWriter file(path, durability);
  file.write(contents.data(), contents.size());
  file.commit();
}

AtomicFileWriter::AtomicFileWriter(std::string path, Durability durability)
    : path_(std::move(path)), tmp_(temporary_name(path_)), durability_(durability) {
  namespace fs = std::filesystem;
  const fs::path target(path_);
  if (target.has_parent_path()) create_folder(target.parent_path().string());
  std::error_code ec;
  if (fs::is_directory(target, ec)) throw IoError(fmt::format("{}: cannot write the file: a folder is there", path_));
  fd_ = ::open(tmp_.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd_ < 0) throw IoError(fmt::format("{}: cannot open for writing: {}", tmp_, std::strerror(errno)));
}

AtomicFileWriter::~AtomicFileWriter() {
  if (committed_) return;
  if (fd_ >= 0) ::close(fd_);
  ::unlink(tmp_.c_str());  // best effort: the error that got here is what matters
}

void AtomicFileWriter::write(const void* data, std::size_t size) {
  const char* p = static_cast<const char*>(data);
  if (buffer_.size() + size <= kBufferBytes) {
    buffer_.append(p, size);  // small writes (a checkpoint's fields) go out in large blocks
    return;
  }
  flush_buffer();
  if (size < kBufferBytes) {
    buffer_.append(p, size);
  } else {
    write_through(p, size);
  }
}

void AtomicFileWriter::flush_buffer() {
  write_through(buffer_.data(), buffer_.size());
  buffer_.clear();
}

void AtomicFileWriter::write_through(const char* p, std::size_t size) {
  if (failed_errno_ != 0) return;  // reported by commit()
  while (size > 0) {
    const ssize_t n = ::write(fd_, p, size);
    if (n < 0) {
      if (errno == EINTR) continue;
      failed_errno_ = errno;
      return;
    }
    p += n;
    size -= static_cast<std::size_t>(n);
  }
}

void AtomicFileWriter::commit() {
  flush_buffer();
  if (failed_errno_ != 0) {
    throw IoError(fmt::format("{}: write failed: {}", tmp_, std::strerror(failed_errno_)));
  }
  if (durability_ == Durability::synced && ::fsync(fd_) != 0) {
    throw IoError(fmt::format("{}: cannot flush to disk (fsync): {}", tmp_, std::strerror(errno)));
  }
  const int closed = ::close(fd_);
  fd_ = -1;
  if (closed != 0) throw IoError(fmt::format("{}: write failed on close: {}", tmp_, std::strerror(errno)));
  if (::rename(tmp_.c_str(), path_.c_str()) != 0) {
    throw IoError(fmt::format("{}: cannot rename the temporary {} over it: {}", path_, tmp_, std::strerror(errno)));
  }
  committed_ = true;
  if (durability_ == Durability::synced) sync_directory_of(path_);
}

}  // namespace helica
