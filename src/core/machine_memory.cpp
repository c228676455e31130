#include "core/machine_memory.hpp"

#include <algorithm>
#include <fstream>
#include <string>

#include <unistd.h>

namespace helica {

namespace {

// cgroup v2 (memory.max) or v1 (memory.limit_in_bytes) of this process; 0 when none is set.
std::uint64_t cgroup_limit_bytes() {
  for (const char* file : {"/sys/fs/cgroup/memory.max", "/sys/fs/cgroup/memory/memory.limit_in_bytes"}) {
    std::ifstream in(file);
    std::string text;
    if (!(in >> text) || text == "max") continue;
    try {
      const unsigned long long v = std::stoull(text);
      if (v > 0 && v < (1ull << 60)) return v;
    } catch (...) {
    }
  }
  return 0;
}

}  // namespace

std::uint64_t usable_memory_bytes() {
  const long pages = ::sysconf(_SC_PHYS_PAGES), page = ::sysconf(_SC_PAGESIZE);
  std::uint64_t physical = pages > 0 && page > 0 ? static_cast<std::uint64_t>(pages) * static_cast<std::uint64_t>(page)
                                                 : (std::uint64_t{1} << 40);
  const std::uint64_t limit = cgroup_limit_bytes();
  return limit > 0 ? std::min(physical, limit) : physical;
}

}  // namespace helica
