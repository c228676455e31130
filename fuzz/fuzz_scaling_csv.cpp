// Fuzz harness: a scaling-law runs table (design, rpm, power_W, velocity_m_s) through its reader.
#include <cstddef>
#include <cstdint>
#include <string>

#include "core/error.hpp"
#include "scaling/tables.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    helica::scaling::parse_runs(text, "fuzz.csv");
  } catch (const helica::Error&) {
  }
  return 0;
}
