// Inputs the checkpoint fuzz harness found (tests/fuzz_inputs/checkpoint/, as the reader saw
// them: size and checksum valid): each is refused with an Error or read, never undefined
// behaviour (the ASan + UBSan build of this suite, scripts/check_deep.sh, is what sees it).
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

#include "core/error.hpp"
#include "dem/checkpoint.hpp"

namespace helica {
namespace {

TEST(CheckpointFuzzInputs, EachIsRefusedOrReadWithoutUndefinedBehaviour) {
  const std::filesystem::path dir = std::filesystem::path(HELICA_SOURCE_DIR) / "tests" / "fuzz_inputs" / "checkpoint";
  int inputs = 0;
  for (const auto& e : std::filesystem::directory_iterator(dir)) {
    std::ifstream in(e.path(), std::ios::binary);
    const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    SCOPED_TRACE(e.path().filename().string());
    try {
      parse_checkpoint(bytes, e.path().string());
    } catch (const Error&) {
    }
    ++inputs;
  }
  EXPECT_GE(inputs, 1);
}

}  // namespace
}  // namespace helica
