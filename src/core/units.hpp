// The unit conversions at Helica's edges (configs, tables, messages), in one place: inside,
// everything is SI (m, kg, s, rad, rad/s). Each conversion is one expression, used everywhere.
#pragma once

#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "core/types.hpp"

namespace helica {

// Revolutions per minute <-> radians per second.
constexpr double rpm_to_rad_s(double rpm) { return rpm * 2.0 * kPi / 60.0; }
constexpr double rad_s_to_rpm(double omega) { return omega * 60.0 / (2.0 * kPi); }
std::vector<double> rpm_to_rad_s(const std::vector<double>& rpm);
std::vector<double> rad_s_to_rpm(const std::vector<double>& omega);

// Degrees <-> radians.
constexpr double deg_to_rad(double deg) { return deg * kPi / 180.0; }
constexpr double rad_to_deg(double rad) { return rad * 180.0 / kPi; }
inline constexpr double kDegreesPerRadian = 180.0 / kPi;  // for a factor applied to many angles

// Lengths as CAD files give them ([mesh] unit = "mm"): metres per unit for "m", "cm", "mm"
// and "in", or none for another name.
std::optional<double> metres_per_length_unit(std::string_view unit);
const std::vector<std::string>& length_unit_names();

}  // namespace helica
