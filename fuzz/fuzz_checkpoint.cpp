// Fuzz harness: a checkpoint's bytes through the reader. Most mutations fail the size or the
// checksum check, so for half the inputs (first byte even) both are made to match: then the
// reader's own checks of counts, offsets and body entries meet the damage.
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <string>

#include "core/error.hpp"
#include "dem/checkpoint.hpp"
#include "io/hash.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  std::string bytes(reinterpret_cast<const char*>(data), size);
  // The layout: magic (8), version (4), payload size (8), payload, checksum of the payload (8).
  constexpr std::size_t kHeader = 8 + 4 + 8;
  if (size > kHeader + 8 && (data[0] & 1) == 0) {
    const std::uint64_t payload = bytes.size() - kHeader - 8;
    std::memcpy(bytes.data() + 12, &payload, 8);
    const std::uint64_t sum = helica::fnv1a64(bytes.data() + kHeader, payload);
    std::memcpy(bytes.data() + bytes.size() - 8, &sum, 8);
  }
  try {
    helica::parse_checkpoint(bytes, "fuzz.ckpt");
  } catch (const helica::Error&) {
  }
  return 0;
}
