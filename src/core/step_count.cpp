#include "core/step_count.hpp"

#include <cmath>

#include <fmt/format.h>

#include "core/error.hpp"

namespace helica {

std::int64_t steps_in(double seconds, double dt, std::string_view what) {
  if (!(std::isfinite(seconds) && seconds >= 0)) {
    throw Error(fmt::format("{}: {} s is not a finite, non-negative time", what, seconds));
  }
  if (!(std::isfinite(dt) && dt > 0)) throw Error(fmt::format("{}: the time step {} s is not a positive number", what, dt));
  const double n = std::round(seconds / dt);
  if (!(n <= kMaxSteps)) {
    throw Error(fmt::format("{}: {:.4g} s at a time step of {:.4g} s is {:.3g} steps, more than the {:.0e} one run "
                            "may take (years of computing): shorten it, or check the time step and the values it "
                            "comes from (grain size, density, Young's modulus)",
                            what, seconds, dt, n, kMaxSteps));
  }
  return static_cast<std::int64_t>(n);
}

}  // namespace helica
