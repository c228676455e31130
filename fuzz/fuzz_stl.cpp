// Fuzz harness: an STL file's bytes (binary or ASCII) through the reader and its welding.
#include <cstddef>
#include <cstdint>
#include <string>

#include "core/error.hpp"
#include "geometry/stl.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string bytes(reinterpret_cast<const char*>(data), size);
  try {
    helica::parse_stl(bytes, "fuzz.stl", 1.0);
  } catch (const helica::Error&) {
  }
  return 0;
}
