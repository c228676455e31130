// Wall-clock seconds for timers that report where a run's time went (benchmarks, summaries);
// never state: nothing a simulation computes depends on them.
#pragma once

#include <chrono>

namespace helica {

inline double seconds_since(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
}

}  // namespace helica
