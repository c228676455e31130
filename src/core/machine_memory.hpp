// The memory this process may use: the machine's physical memory, or less where a cgroup
// (a container, a Slurm job) limits it. Inputs whose setup would need more are refused up front.
#pragma once

#include <cstdint>

namespace helica {

std::uint64_t usable_memory_bytes();

}  // namespace helica
