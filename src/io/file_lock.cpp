#include "io/file_lock.hpp"

#include <cerrno>
#include <chrono>
#include <cstring>
#include <ctime>
#include <filesystem>

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <fmt/format.h>

#include "core/error.hpp"

namespace helica {

FileLock::FileLock(const std::string& path) {
  const std::string lock = path + ".lock";
  const std::filesystem::path dir = std::filesystem::path(lock).parent_path();
  std::error_code ec;
  if (!dir.empty()) std::filesystem::create_directories(dir, ec);
  fd_ = ::open(lock.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (fd_ < 0) throw IoError(fmt::format("{}: cannot open the lock file: {}", lock, std::strerror(errno)));
  while (::flock(fd_, LOCK_EX) != 0) {
    if (errno == EINTR) continue;
    const int e = errno;
    ::close(fd_);
    throw IoError(fmt::format("{}: cannot lock: {}", lock, std::strerror(e)));
  }
}

FileLock::~FileLock() {
  if (fd_ >= 0) {
    ::flock(fd_, LOCK_UN);
    ::close(fd_);
  }
}

namespace {

std::string read_holder(int fd) {
  char text[512] = {};
  const ssize_t n = ::pread(fd, text, sizeof text - 1, 0);
  std::string s(text, n > 0 ? static_cast<std::size_t>(n) : 0);
  while (!s.empty() && (s.back() == '\n' || s.back() == '\0')) s.pop_back();
  return s.empty() ? "a process that has not yet written its name" : s;
}

}  // namespace

OutputFolderLock::OutputFolderLock(const std::string& folder) : path_((std::filesystem::path(folder) / ".helica.lock").string()) {
  // The holder removes the file when it lets go; a process that opened the file just before
  // then holds a lock on a file no longer there, so the lock counts only while the path still
  // names the locked file.
  for (int attempt = 0; attempt < 100; ++attempt) {
    fd_ = ::open(path_.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
    if (fd_ < 0) throw IoError(fmt::format("{}: cannot open the output folder's lock file: {}", path_, std::strerror(errno)));
    if (::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
      const int e = errno;
      const std::string holder = read_holder(fd_);
      ::close(fd_);
      fd_ = -1;
      if (e == EWOULDBLOCK) {
        throw IoError(fmt::format("{}: this output folder is in use by another Helica run ({}); give this run "
                                  "another --output, or wait for that one to end",
                                  folder, holder));
      }
      if (e == EINTR) continue;
      throw IoError(fmt::format("{}: cannot lock: {}", path_, std::strerror(e)));
    }
    struct stat held {}, named {};
    if (::fstat(fd_, &held) == 0 && ::stat(path_.c_str(), &named) == 0 && held.st_ino == named.st_ino &&
        held.st_dev == named.st_dev) {
      char host[256] = {};
      if (::gethostname(host, sizeof host - 1) != 0) host[0] = '\0';
      const std::time_t now = std::time(nullptr);
      char when[32] = {};
      std::strftime(when, sizeof when, "%Y-%m-%d %H:%M:%S", std::localtime(&now));
      const std::string text = fmt::format("pid {} on {}, since {}\n", static_cast<long>(::getpid()), host, when);
      if (::ftruncate(fd_, 0) == 0) {
        [[maybe_unused]] const ssize_t n = ::pwrite(fd_, text.data(), text.size(), 0);
      }
      return;
    }
    ::close(fd_);
    fd_ = -1;
  }
  throw IoError(fmt::format("{}: cannot lock: the file keeps being replaced", path_));
}

OutputFolderLock::~OutputFolderLock() {
  if (fd_ < 0) return;
  ::unlink(path_.c_str());
  ::flock(fd_, LOCK_UN);
  ::close(fd_);
}

}  // namespace helica
