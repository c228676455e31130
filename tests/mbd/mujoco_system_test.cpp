// MujocoSystem's loaders: a model MuJoCo cannot take is an Error naming it, never the process
// exiting (MuJoCo's default on a fatal error: an empty model text made the program exit).
#include "mbd/mujoco_system.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

#include <unistd.h>

#include "../test_support.hpp"
#include "core/error.hpp"

namespace helica {
namespace {

using testing_support::error_of;

std::string read_all(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

TEST(MujocoSystem, AnEmptyModelIsAnErrorNotAnExit) {
  const std::filesystem::path inputs = std::filesystem::path(HELICA_SOURCE_DIR) / "tests" / "fuzz_inputs" / "mjcf";
  const std::string empty = read_all(inputs / "empty.xml");
  EXPECT_NE(error_of([&] { MujocoSystem::from_xml(empty, "empty.xml"); }).find("empty.xml: the model text is empty"),
            std::string::npos);
  const std::filesystem::path file =
      std::filesystem::temp_directory_path() / ("helica_empty_model_" + std::to_string(::getpid()) + ".xml");
  { std::ofstream(file) << ""; }
  EXPECT_NE(error_of([&] { MujocoSystem::from_file(file.string()); }).find("MuJoCo"), std::string::npos);
  std::filesystem::remove(file);
  EXPECT_NE(error_of([&] { MujocoSystem::from_xml("<mujoco><worldbody><body>", "cut.xml"); }).find("cut.xml"),
            std::string::npos);
}

TEST(MujocoSystem, TheFuzzSeedCraftLoads) {
  const std::string xml = read_all(std::filesystem::path(HELICA_SOURCE_DIR) / "fuzz" / "seeds" / "craft.xml");
  EXPECT_EQ(error_of([&] { MujocoSystem::from_xml(xml, "craft.xml"); }), "");
}

}  // namespace
}  // namespace helica
