// Advisory locks between processes. FileLock: an exclusive lock on a file path, held for a
// scope, between the processes of a study or sweep that may build the same bed at once (MPI
// ranks, Slurm array tasks): the first builds it, the others wait and then reuse it (flock on
// `<path>.lock`, which stays on disk). OutputFolderLock: a run's claim on its output folder.
#pragma once

#include <string>

namespace helica {

class FileLock {
 public:
  explicit FileLock(const std::string& path);  // blocks until the lock is held; throws helica::IoError
  ~FileLock();
  FileLock(const FileLock&) = delete;
  FileLock& operator=(const FileLock&) = delete;

 private:
  int fd_ = -1;
};

// Held while a run writes into a folder (`<folder>/.helica.lock`, holding the pid, host and
// start time of the holder; removed on release). A second run given the same folder does not
// wait: it is refused with a message naming the first. The lock dies with its process (kill -9
// included), so a stale file never blocks a later run.
class OutputFolderLock {
 public:
  explicit OutputFolderLock(const std::string& folder);  // throws helica::IoError when held elsewhere
  ~OutputFolderLock();
  OutputFolderLock(const OutputFolderLock&) = delete;
  OutputFolderLock& operator=(const OutputFolderLock&) = delete;

 private:
  std::string path_;
  int fd_ = -1;
};

}  // namespace helica
