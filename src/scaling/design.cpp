#include "scaling/design.hpp"

#include <cmath>

#include <fmt/format.h>

#include "core/error.hpp"
#include "core/types.hpp"

namespace helica::scaling {

namespace {

bool positive_finite(double v) { return std::isfinite(v) && v > 0.0; }

std::string label(const Design& d) { return d.name.empty() ? std::string(kind_name(d.kind)) : d.name; }

// Loading group rho D L^2 / M (wheel) or rho l p^2 / m (screw).
double loading_group(const Design& d, double rho) {
  const double L = characteristic_length(d);
  return rho * *d.span * L * L / *d.mass;
}

}  // namespace


const char* span_key(VehicleKind kind) { return kind == VehicleKind::wheel ? "width" : "length"; }
const char* characteristic_key(VehicleKind kind) {
  return kind == VehicleKind::wheel ? "diameter" : "pitch";
}

double characteristic_length(const Design& d) {
  if (d.lengths.empty()) throw Error(fmt::format("design '{}': has no {}", label(d), characteristic_key(d.kind)));
  const double first = d.lengths.front().value;
  return d.kind == VehicleKind::wheel ? 0.5 * first : first;
}

std::optional<double> length_of(const Design& d, const std::string& key) {
  for (const auto& l : d.lengths) {
    if (l.key == key) return l.value;
  }
  return std::nullopt;
}

Design make_wheel(std::string name, double diameter, double width, double mass, std::vector<double> omega,
                  double gravity, double grouser_height) {
  Design d;
  d.kind = VehicleKind::wheel;
  d.name = std::move(name);
  d.gravity = gravity;
  d.mass = mass;
  d.omega = std::move(omega);
  d.lengths.push_back({"diameter", diameter});
  if (grouser_height != 0.0) d.lengths.push_back({"grouser_height", grouser_height});
  d.span = width;
  return d;
}

Design make_screw(std::string name, double pitch, double outer_radius, double inner_radius, double length,
                  double mass, std::vector<double> omega, double gravity, int blades) {
  Design d;
  d.kind = VehicleKind::screw;
  d.name = std::move(name);
  d.gravity = gravity;
  d.mass = mass;
  d.omega = std::move(omega);
  d.lengths.push_back({"pitch", pitch});
  d.lengths.push_back({"outer_radius", outer_radius});
  if (inner_radius != 0.0) d.lengths.push_back({"inner_radius", inner_radius});
  d.span = length;
  if (blades != 0) d.shape.emplace_back("blades", std::to_string(blades));
  return d;
}

void validate(const Design& d) {
  const std::string who = fmt::format("design '{}'", label(d));
  if (d.lengths.empty() || d.lengths.front().key != characteristic_key(d.kind)) {
    throw Error(fmt::format("{}: the first length must be the {} ({})", who, characteristic_key(d.kind),
                            d.kind == VehicleKind::wheel ? "L = diameter / 2" : "L = pitch"));
  }
  for (const auto& l : d.lengths) {
    if (!positive_finite(l.value)) throw Error(fmt::format("{}: {} must be > 0 m, got {}", who, l.key, l.value));
  }
  if (d.span && !positive_finite(*d.span)) {
    throw Error(fmt::format("{}: {} must be > 0 m, got {}", who, span_key(d.kind), *d.span));
  }
  if (d.mass && !positive_finite(*d.mass)) throw Error(fmt::format("{}: mass must be > 0 kg, got {}", who, *d.mass));
  if (!positive_finite(d.gravity) || d.gravity > 1000.0) {
    throw Error(fmt::format("{}: gravity must be in (0, 1000] m/s^2, got {}", who, d.gravity));
  }
  for (std::size_t i = 0; i < d.omega.size(); ++i) {
    if (!positive_finite(d.omega[i])) {
      throw Error(fmt::format("{}: speed {} must be > 0 rpm, got {:g}", who, i + 1, rad_s_to_rpm(d.omega[i])));
    }
  }
  if (d.bulk_density && !positive_finite(*d.bulk_density)) {
    throw Error(fmt::format("{}: bulk_density must be > 0 kg/m^3, got {}", who, *d.bulk_density));
  }
  if (d.kind == VehicleKind::screw) {
    const auto ro = length_of(d, "outer_radius");
    const auto ri = length_of(d, "inner_radius");
    if (ro && ri && !(*ri < *ro)) {
      throw Error(fmt::format("{}: inner_radius ({} m) must be smaller than outer_radius ({} m)", who, *ri, *ro));
    }
  } else {
    const auto h = length_of(d, "grouser_height");
    if (h && !(*h < d.lengths.front().value / 2.0)) {
      throw Error(fmt::format("{}: grouser_height ({} m) must be smaller than the wheel radius ({} m)", who, *h,
                              d.lengths.front().value / 2.0));
    }
  }
}

std::vector<Quantity> quantities(const Design& d) {
  std::vector<Quantity> q;
  for (std::size_t i = 0; i < d.lengths.size(); ++i) {
    q.push_back({d.lengths[i].key, "m", d.lengths[i].value, exponents::length, i == 0 ? 0 : -1});
  }
  if (d.span) q.push_back({span_key(d.kind), "m", *d.span, exponents::span, -1});
  if (d.mass) q.push_back({"mass", "kg", *d.mass, exponents::mass, 1});
  q.push_back({"gravity", "m/s^2", d.gravity, exponents::gravity, 2});
  for (std::size_t i = 0; i < d.omega.size(); ++i) {
    q.push_back({fmt::format("speed[{}]", i + 1), "rad/s", d.omega[i], exponents::speed, -1});
  }
  return q;
}

Design scale_design(const Design& base, const Scalars& sc, const std::string& name) {
  validate(sc, base.kind);
  Design out = base;
  out.name = name;
  for (auto& l : out.lengths) l.value *= factor(sc, exponents::length);
  if (out.span) *out.span *= factor(sc, exponents::span);
  if (out.mass) *out.mass *= factor(sc, exponents::mass);
  out.gravity *= factor(sc, exponents::gravity);
  for (auto& w : out.omega) w *= factor(sc, exponents::speed);
  return out;
}

std::vector<Group> groups(const Design& d) {
  std::vector<Group> out;
  const double L = characteristic_length(d);
  const bool wheel = d.kind == VehicleKind::wheel;
  const double rho = d.bulk_density.value_or(kReferenceDensity);
  const char* Ls = wheel ? "L" : "p";
  for (std::size_t i = 1; i < d.lengths.size(); ++i) {
    out.push_back({fmt::format("{}/{}", d.lengths[i].key, Ls), d.lengths[i].value / L, true});
  }
  if (d.span && d.mass) {
    out.push_back({wheel ? "rho D L^2/M" : "rho l p^2/m", loading_group(d, rho), true});
  }
  if (!wheel && d.mass) out.push_back({"rho p^3/m", rho * L * L * L / *d.mass, false});
  for (double w : d.omega) {
    out.push_back({fmt::format("g/({} w^2) at {:.4g} rpm", Ls, rad_s_to_rpm(w)), d.gravity / (L * w * w), true});
  }
  return out;
}

double power_group(const Design& d, double power) {
  if (!d.mass) throw Error(fmt::format("design '{}': the power group needs the mass", label(d)));
  const double L = characteristic_length(d);
  return power / (*d.mass * d.gravity * std::sqrt(L * d.gravity));
}

double velocity_group(const Design& d, double velocity) {
  return velocity / std::sqrt(characteristic_length(d) * d.gravity);
}

double dimensionless_time(const Design& d, double t) {
  return t * std::sqrt(d.gravity / characteristic_length(d));
}

std::vector<std::string> plausibility_warnings(const Design& d) {
  // Bounds are wide on purpose (about two decades past any rover, lander or test rig): they
  // catch factor-1000 unit slips, not unusual designs.
  constexpr double kLoadLo = 1e-3, kLoadHi = 1e2;
  constexpr double kFroudeLo = 1e-2, kFroudeHi = 1e5;
  std::vector<std::string> out;
  const std::string who = fmt::format("design '{}'", label(d));
  const double L = characteristic_length(d);
  if (d.span && d.mass) {
    const double rho = d.bulk_density.value_or(kReferenceDensity);
    const double g = loading_group(d, rho);
    if (g < kLoadLo || g > kLoadHi) {
      out.push_back(fmt::format(
          "{}: loading group {} = {:.3g} is outside [{:g}, {:g}] (mass {:.6g} kg, {} {:.6g} m, L {:.6g} m, "
          "rho {:g} kg/m^3): check units (mass in kg, not g; lengths in m, not mm)",
          who, d.kind == VehicleKind::wheel ? "rho D L^2/M" : "rho l p^2/m", g, kLoadLo, kLoadHi, *d.mass,
          span_key(d.kind), *d.span, L, rho));
    }
  }
  for (double w : d.omega) {
    const double fr = d.gravity / (L * w * w);
    if (fr < kFroudeLo || fr > kFroudeHi) {
      out.push_back(fmt::format(
          "{}: g/(L w^2) = {:.3g} at {:g} rpm is outside [{:g}, {:g}]: check units (speeds in rev/min, "
          "lengths in m)",
          who, fr, rad_s_to_rpm(w), kFroudeLo, kFroudeHi));
    }
  }
  return out;
}

}  // namespace helica::scaling
