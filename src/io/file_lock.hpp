// An exclusive lock on a file path, held for a scope, between the processes of a study or sweep
// that may build the same bed at once (MPI ranks, Slurm array tasks): the first builds it, the
// others wait and then reuse it. Advisory (flock on `<path>.lock`, which stays on disk).
#pragma once

#include <string>

namespace helica {

class FileLock {
 public:
  explicit FileLock(const std::string& path);  // blocks until the lock is held; throws helica::Error
  ~FileLock();
  FileLock(const FileLock&) = delete;
  FileLock& operator=(const FileLock&) = delete;

 private:
  int fd_ = -1;
};

}  // namespace helica
