#include "io/atomic_file.hpp"

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <gtest/gtest.h>
#include <unistd.h>

#include "core/error.hpp"
#include "../test_support.hpp"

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
  EXPECT_FALSE(testing_support::temporary_left_beside(target));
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
  EXPECT_FALSE(testing_support::temporary_left_beside(target));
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

TEST(AtomicFile, TheTemporaryIsNamedForTheProcessAndLargeSyncedWritesRoundTrip) {
  Scratch s("named");
  const fs::path target = s / "state.ckpt";
  const std::string big(3u << 20, 'x');  // past the writer's 1 MiB buffer
  {
    AtomicFileWriter file(target.string(), Durability::synced);
    file.write("head", 4);
    file.write(big.data(), big.size());
    bool named = false;
    for (const auto& e : fs::directory_iterator(target.parent_path())) {
      const std::string n = e.path().filename().string();
      named |= n.find("state.ckpt.") == 0 && n.find("." + std::to_string(::getpid()) + ".tmp") != std::string::npos;
    }
    EXPECT_TRUE(named);  // two processes writing one path never share a temporary
    file.commit();
  }
  EXPECT_EQ(read_all(target), "head" + big);
  EXPECT_FALSE(testing_support::temporary_left_beside(target));
}

TEST(AtomicFile, AFolderInThePlaceOfTheFileOrOfItsFolderIsAnIoErrorNamingIt) {
  Scratch s("folder");
  fs::create_directories(s / "taken");
  try {
    write_file_atomic((s / "taken").string(), "x");
    ADD_FAILURE() << "no error";
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find("taken: cannot write the file: a folder is there"), std::string::npos)
        << e.what();
  }
  write_file_atomic((s / "plain").string(), "x");
  try {
    write_file_atomic((s / "plain" / "below.json").string(), "x");
    ADD_FAILURE() << "no error";
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find("plain: cannot create the folder"), std::string::npos) << e.what();
  }
  EXPECT_THROW(create_folder(""), IoError);
}

}  // namespace
}  // namespace helica
