// A design as the scaling laws see it (outline lengths, span, craft mass, speeds, gravity),
// its scaled companion, its non-dimensional groups and the unit-mistake plausibility flags.
#pragma once

#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "core/units.hpp"
#include "scaling/law.hpp"

namespace helica::scaling {

// An outline length in metres that scales with the size scalar (wheel diameter and grouser
// height; screw pitch and radii). `key` is the config key it came from.
struct Length {
  std::string key;
  double value = 0.0;
};

struct Design {
  VehicleKind kind = VehicleKind::wheel;
  std::string name;
  double gravity = 9.81;            // m/s^2, magnitude
  std::optional<double> mass;       // craft mass, kg (unknown in some tables)
  std::vector<double> omega;        // motor angular speeds, rad/s (tables and configs give rev/min)
  // The first length is the characteristic one: the wheel "diameter" (L = diameter / 2) or the
  // screw "pitch" (L = p). All lengths scale with the size scalar.
  std::vector<Length> lengths;
  std::optional<double> span;       // wheel "width" / screw "length", m
  // Descriptors that are not scaled but must match between a base and its companion for the
  // shape f to be the same (blade count, grouser count and type).
  std::vector<std::pair<std::string, std::string>> shape;
  // Bulk density of the medium for the loading groups; when unset, groups use kReferenceDensity.
  std::optional<double> bulk_density;
};

// Speeds are rad/s inside; rev/min is converted where files and tables are read or written
// (core/units.hpp).

inline constexpr double kReferenceDensity = 1500.0;  // kg/m^3, typical loose sand / regolith

const char* span_key(VehicleKind kind);            // "width" / "length"
const char* characteristic_key(VehicleKind kind);  // "diameter" / "pitch"

// L in the groups: wheel radius (diameter / 2), screw pitch.
double characteristic_length(const Design& d);
// Value of an outline length by key, or nullopt.
std::optional<double> length_of(const Design& d, const std::string& key);

// Builders for the two shapes; a grouser height or inner radius of 0 means "none".
Design make_wheel(std::string name, double diameter, double width, double mass, std::vector<double> omega,
                  double gravity = 9.81, double grouser_height = 0.0);
Design make_screw(std::string name, double pitch, double outer_radius, double inner_radius, double length,
                  double mass, std::vector<double> omega, double gravity = 9.81, int blades = 0);

// Throws helica::Error naming the design and quantity when a length, mass, speed or gravity is
// not finite and > 0, or an outline is impossible (screw inner radius >= outer radius).
void validate(const Design& d);

// One scaled quantity of a design, for the check and the solver.
struct Quantity {
  std::string key;   // "diameter", "width", "mass", "gravity", "speed[1]", ...
  std::string unit;
  double value = 0.0;
  Exponents exponents{};
  int defines = -1;  // index of the scalar this quantity defines (L -> size, M -> mass, g -> gravity)
};
std::vector<Quantity> quantities(const Design& d);

// The companion: every quantity multiplied by its law factor.
Design scale_design(const Design& base, const Scalars& scalars, const std::string& name);

// A non-dimensional group. `held` is false for groups the law does not keep fixed (rho p^3/m
// varies as a^3/b under HGSL), so users see which similarity the law gives up.
struct Group {
  std::string name;
  double value = 0.0;
  bool held = true;
};
std::vector<Group> groups(const Design& d);

// Output groups P / (M g sqrt(L g)) and V / sqrt(L g), and dimensionless time t sqrt(g / L).
double power_group(const Design& d, double power);
double velocity_group(const Design& d, double velocity);
double dimensionless_time(const Design& d, double t);

// Warnings for groups far outside the range any granular vehicle reaches, which is how a mass in
// grams or a length in millimetres shows up. Empty when everything is plausible.
std::vector<std::string> plausibility_warnings(const Design& d);

}  // namespace helica::scaling
