// FileLock: a second holder of one path's lock waits until the first lets go (the bed a study's
// processes share is built once), and a path where no lock file can be made is a clear error.
#include "io/file_lock.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <filesystem>
#include <string>
#include <thread>

#include <sys/wait.h>
#include <unistd.h>

#include "core/error.hpp"

namespace helica {
namespace {

namespace fs = std::filesystem;

TEST(FileLock, ASecondHolderWaitsForTheFirst) {
  const fs::path dir = fs::path(HELICA_BINARY_DIR) / "test_scratch" / "file_lock";
  fs::remove_all(dir);
  const std::string path = (dir / "beds" / "bed_earth.ckpt").string();  // folders made as needed
  std::atomic<bool> held{false}, first_done{false}, first_done_seen_by_second{false};
  std::thread first([&] {
    const FileLock lock(path);
    held = true;
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
    first_done = true;  // still holding the lock
  });
  while (!held) std::this_thread::yield();
  {
    const FileLock lock(path);  // flock works per open file: threads exclude each other as processes do
    first_done_seen_by_second = first_done.load();
  }
  first.join();
  EXPECT_TRUE(first_done_seen_by_second);
  EXPECT_TRUE(fs::exists(path + ".lock"));
  { const FileLock again(path); }  // free again once both let go
}

TEST(FileLock, PathUnderAFileIsAClearError) {
  const fs::path dir = fs::path(HELICA_BINARY_DIR) / "test_scratch" / "file_lock_bad";
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string file = (dir / "not_a_folder").string();
  { std::FILE* f = std::fopen(file.c_str(), "w"); ASSERT_NE(f, nullptr); std::fclose(f); }
  try {
    const FileLock lock(file + "/bed.ckpt");
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("not_a_folder/bed.ckpt.lock"), std::string::npos) << what;
    EXPECT_NE(what.find("cannot open the lock file"), std::string::npos) << what;
  }
}

TEST(OutputFolderLock, ASecondRunIntoTheFolderIsRefusedNamingTheFirst) {
  const fs::path dir = fs::path(HELICA_BINARY_DIR) / "test_scratch" / "folder_lock";
  fs::remove_all(dir);
  fs::create_directories(dir);
  {
    const OutputFolderLock first(dir.string());
    EXPECT_TRUE(fs::exists(dir / ".helica.lock"));
    try {
      const OutputFolderLock second(dir.string());
      ADD_FAILURE() << "the second lock was granted";
    } catch (const IoError& e) {
      const std::string what = e.what();
      EXPECT_NE(what.find("in use by another Helica run (pid " + std::to_string(::getpid()) + " on "),
                std::string::npos)
          << what;
      EXPECT_NE(what.find("another --output"), std::string::npos) << what;
    }
  }
  EXPECT_FALSE(fs::exists(dir / ".helica.lock"));  // removed on release
  const OutputFolderLock again(dir.string());
}

TEST(OutputFolderLock, AHolderKilledWithoutReleasingLeavesNoLockBehind) {
  const fs::path dir = fs::path(HELICA_BINARY_DIR) / "test_scratch" / "folder_lock_killed";
  fs::remove_all(dir);
  fs::create_directories(dir);
  const pid_t child = ::fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    new OutputFolderLock(dir.string());  // never released: the process ends as kill -9 ends it
    ::_exit(0);
  }
  int status = 0;
  ASSERT_EQ(::waitpid(child, &status, 0), child);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_TRUE(fs::exists(dir / ".helica.lock"));  // the stale file is there ...
  const OutputFolderLock next(dir.string());      // ... and does not block the next run
}

}  // namespace
}  // namespace helica
