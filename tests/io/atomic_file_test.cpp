#include "io/atomic_file.hpp"

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <gtest/gtest.h>
#include <unistd.h>

#include "core/error.hpp"

namespace helica {
namespace {

namespace fs = std::filesystem;

std::string read_all(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// A fresh folder per test (named after the test and the process), removed when it ends.
class Scratch {
 public:
  explicit Scratch(const std::string& name)
      : dir_(fs::temp_directory_path() / ("helica_atomic_" + name + "_" + std::to_string(::getpid()))) {
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  ~Scratch() { fs::remove_all(dir_); }
  fs::path operator/(const std::string& f) const { return dir_ / f; }

 private:
  fs::path dir_;
};

TEST(AtomicFile, StreamedPiecesReplaceTheTargetOnlyAtCommit) {
  Scratch s("commit");
  const fs::path target = s / "out.bin";
  write_file_atomic(target.string(), "old contents");
  {
    AtomicFileWriter file(target.string());
    file.write("new ", 4);
    file.write("contents", 8);
    // Until the commit a reader still sees the whole previous file.
    EXPECT_EQ(read_all(target), "old contents");
    file.commit();
  }
  EXPECT_EQ(read_all(target), "new contents");
  EXPECT_FALSE(fs::exists(target.string() + ".tmp"));
}

TEST(AtomicFile, AWriterLeftWithoutCommitLeavesTheTargetAndNoTemporary) {
  Scratch s("abandon");
  const fs::path target = s / "out.bin";
  write_file_atomic(target.string(), "kept");
  try {
    AtomicFileWriter file(target.string());
    file.write("half of a new fi", 16);
    throw Error("something failed while writing");
  } catch (const Error&) {
  }
  EXPECT_EQ(read_all(target), "kept");
  EXPECT_FALSE(fs::exists(target.string() + ".tmp"));
}

TEST(AtomicFile, AnUnwritablePlaceIsRefusedWithItsPath) {
  Scratch s("unwritable");
  const fs::path blocker = s / "plain_file";
  write_file_atomic(blocker.string(), "x");
  // A file where a folder should be: the temporary cannot be made.
  const std::string target = (blocker / "out.bin").string();
  try {
    AtomicFileWriter file(target);
    FAIL() << "opening under a plain file succeeded";
  } catch (const std::exception& e) {
    EXPECT_NE(std::string(e.what()).find("plain_file"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace helica
