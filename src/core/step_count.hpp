// Simulated time converted to a count of time steps, with the count bounded before it is used:
// a duration of 1e20 s or a time step of 1e-150 s is refused instead of overflowing a counter.
#pragma once

#include <cstdint>
#include <string_view>

namespace helica {

// The most time steps one run, settling phase or interval may take: 1e12 steps is years of
// computing at any grain count, so a larger count is a slip in a duration or a material value.
inline constexpr double kMaxSteps = 1e12;

// round(seconds / dt) for seconds >= 0 and dt > 0, both finite; what names the quantity in the
// error (e.g. "--duration", "[bed] settle_time_max") when the count is not finite or too large.
std::int64_t steps_in(double seconds, double dt, std::string_view what);

}  // namespace helica
