// read_regular_file: a folder, a device and a file over its kind's size are refused by name
// before anything is read (a folder given as an STL failed in basic_filebuf::underflow, and
// as checkpoint.ckpt in std::bad_alloc; /dev/zero as an STL read until memory ran out).
#include "io/read_file.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <functional>
#include <string>

#include <unistd.h>

#include "../test_support.hpp"
#include "core/error.hpp"

namespace helica {
namespace {

namespace fs = std::filesystem;

using testing_support::error_of;

TEST(ReadRegularFile, FoldersDevicesMissingAndOversizedFilesAreRefusedByName) {
  const fs::path dir = fs::temp_directory_path() / ("helica_read_file_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir / "a_folder");
  { std::ofstream(dir / "small.stl") << "solid x\nendsolid x\n"; }
  EXPECT_EQ(read_regular_file((dir / "small.stl").string(), "an STL file", 1000), "solid x\nendsolid x\n");
  EXPECT_NE(error_of([&] { read_regular_file((dir / "a_folder").string(), "an STL file", 1000); })
                .find("a_folder: is a folder; expected an STL file"),
            std::string::npos);
  EXPECT_NE(error_of([&] { read_regular_file("/dev/zero", "an STL file", 1000); })
                .find("/dev/zero: is not a regular file (a device or a pipe); expected an STL file"),
            std::string::npos);
  EXPECT_NE(error_of([&] { read_regular_file((dir / "small.stl").string(), "an STL file", 5); })
                .find("19 bytes is more than an STL file may hold here (5 bytes)"),
            std::string::npos);
  try {
    read_regular_file((dir / "absent.ckpt").string(), "a checkpoint", 1000);
    ADD_FAILURE() << "no error";
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find("absent.ckpt: cannot open (expected a checkpoint): no such file"),
              std::string::npos)
        << e.what();
  }
  fs::remove_all(dir);
}

}  // namespace
}  // namespace helica
