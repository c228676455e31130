#include "materials/material.hpp"

#include <cmath>

#include <fmt/format.h>

#include "core/error.hpp"
#include "core/text.hpp"
#include "io/config.hpp"

namespace helica {

namespace {
// Plausible ranges, wide enough for every granular material and every reduced stiffness in use
// (aerogel to osmium; a soft gel to diamond): values outside them are typing slips, and they
// would give time steps of 1e-150 s or 1e140 s.
constexpr double kMinDensity = 1.0, kMaxDensity = 1e5;
constexpr double kMinYoungsModulus = 1e3, kMaxYoungsModulus = 1e13;
constexpr const char* kDensityRange = "[1, 1e5] kg/m^3";
constexpr const char* kYoungsModulusRange = "[1e3, 1e13] Pa";
}  // namespace

void validate(const Material& m, const std::string& context) {
  auto bad = [&](const char* what, double v, const char* range) {
    throw Error(fmt::format("{}: material '{}': {} = {} is out of range ({})", context, m.name, what, v,
                            range));
  };
  if (!(m.density >= kMinDensity && m.density <= kMaxDensity)) bad("density", m.density, kDensityRange);
  if (!(m.youngs_modulus >= kMinYoungsModulus && m.youngs_modulus <= kMaxYoungsModulus)) {
    bad("youngs_modulus", m.youngs_modulus, kYoungsModulusRange);
  }
  if (!(m.poisson_ratio > -1.0 && m.poisson_ratio < 0.5)) bad("poisson_ratio", m.poisson_ratio, "(-1, 0.5)");
}

void validate(const Interaction& i, const std::string& context) {
  if (!(i.restitution > 0.0 && i.restitution <= 1.0)) {
    throw Error(fmt::format("{}: restitution = {} is out of range (0, 1]", context, i.restitution));
  }
  if (!(i.friction >= 0.0) || !std::isfinite(i.friction)) {
    throw Error(fmt::format("{}: friction = {} must be >= 0", context, i.friction));
  }
  if (!(i.rolling_friction >= 0.0) || !std::isfinite(i.rolling_friction)) {
    throw Error(fmt::format("{}: rolling_friction = {} must be >= 0", context, i.rolling_friction));
  }
  if (!(i.cohesion_energy_density >= 0.0) || !std::isfinite(i.cohesion_energy_density)) {
    throw Error(fmt::format("{}: cohesion_energy_density = {} must be >= 0", context, i.cohesion_energy_density));
  }
}

MaterialLibrary MaterialLibrary::presets() {
  // Values of ../shared/spec/data/materials.csv and interactions.csv (checked by a test).
  MaterialLibrary lib;
  lib.add({"glass_beads", 2500.0, 7.0e7, 0.24});
  lib.add({"bp1", 3150.0, 7.3e7, 0.25});
  lib.add({"abs", 1070.0, 1.8e9, 0.35});
  lib.set_interaction("glass_beads", "glass_beads", {0.97, 0.16, 2.5e-5});
  lib.set_interaction("glass_beads", "abs", {0.7, 0.174, 0.162});
  lib.set_interaction("bp1", "bp1", {0.8, 0.56, 0.07});
  lib.set_interaction("bp1", "abs", {0.8, 0.57, 0.17});
  return lib;
}

std::pair<std::string, std::string> MaterialLibrary::key(const std::string& a, const std::string& b) {
  return a < b ? std::make_pair(a, b) : std::make_pair(b, a);
}

void MaterialLibrary::add(const Material& m) {
  validate(m, "materials");
  materials_[m.name] = m;
}

void MaterialLibrary::set_interaction(const std::string& a, const std::string& b, const Interaction& i) {
  validate(i, fmt::format("interaction {}-{}", a, b));
  interactions_[key(a, b)] = i;
}

const Material& MaterialLibrary::material(const std::string& name) const {
  auto it = materials_.find(name);
  if (it == materials_.end()) {
    const std::string hint = closest_match(name, names());
    throw Error(fmt::format("unknown material '{}'{}; known: {}", name,
                            hint.empty() ? "" : fmt::format(" (did you mean '{}'?)", hint),
                            fmt::join(names(), ", ")));
  }
  return it->second;
}

bool MaterialLibrary::has_interaction(const std::string& a, const std::string& b) const {
  return interactions_.count(key(a, b)) > 0;
}

const Interaction& MaterialLibrary::interaction(const std::string& a, const std::string& b) const {
  auto it = interactions_.find(key(a, b));
  if (it == interactions_.end()) {
    throw Error(fmt::format(
        "no interaction defined for the pair '{}'-'{}': add [[interactions]] pair = [\"{}\", \"{}\"] "
        "with restitution, friction and rolling_friction",
        a, b, a, b));
  }
  return it->second;
}

std::vector<std::string> MaterialLibrary::names() const {
  std::vector<std::string> out;
  for (const auto& [k, v] : materials_) out.push_back(k);
  return out;
}

void MaterialLibrary::read_config(const ConfigTable& root) {
  if (auto mats = root.table("materials")) {
    for (const std::string& name : mats->keys()) {
      ConfigTable t = mats->require_table(name);
      Material m;
      const std::string preset = t.get_string("preset", "");
      if (!preset.empty()) {
        MaterialLibrary p = presets();
        if (!p.has(preset)) {
          t.fail("preset", fmt::format("unknown material preset '{}' (presets: {})", preset,
                                       fmt::join(p.names(), ", ")));
        }
        m = p.material(preset);
      } else {
        m.density = t.require_double("density");
        m.youngs_modulus = t.require_double("youngs_modulus");
        m.poisson_ratio = t.require_double("poisson_ratio");
      }
      if (name.find('-') != std::string::npos) {
        t.fail("", fmt::format("material name '{}' must not contain '-' (used in pair names)", name));
      }
      m.name = name;
      m.density = t.get_double("density", m.density);
      m.youngs_modulus = t.get_double("youngs_modulus", m.youngs_modulus);
      m.poisson_ratio = t.get_double("poisson_ratio", m.poisson_ratio);
      try {
        validate(m, t.where());
      } catch (const Error&) {
        if (!(m.density >= kMinDensity && m.density <= kMaxDensity)) {
          t.fail("density", fmt::format("must be in {}, got {}", kDensityRange, m.density));
        }
        if (!(m.youngs_modulus >= kMinYoungsModulus && m.youngs_modulus <= kMaxYoungsModulus)) {
          t.fail("youngs_modulus", fmt::format("must be in {}, got {}", kYoungsModulusRange, m.youngs_modulus));
        }
        t.fail("poisson_ratio", fmt::format("must be in (-1, 0.5), got {}", m.poisson_ratio));
      }
      t.finish();
      materials_[name] = m;
    }
  }
  if (auto pairs = root.table("interactions")) {
    for (const std::string& pair : pairs->keys()) {
      ConfigTable t = pairs->require_table(pair);
      const auto dash = pair.find('-');
      if (dash == std::string::npos || pair.find('-', dash + 1) != std::string::npos) {
        t.fail("", fmt::format("interaction '{}' must be named 'material_a-material_b'", pair));
      }
      const std::string a = pair.substr(0, dash), b = pair.substr(dash + 1);
      for (const auto& n : {a, b}) {
        if (!has(n)) {
          const std::string hint = closest_match(n, names());
          t.fail("", fmt::format("interaction '{}' names unknown material '{}'{}", pair, n,
                                 hint.empty() ? "" : fmt::format(" (did you mean '{}'?)", hint)));
        }
      }
      Interaction i = has_interaction(a, b) ? interaction(a, b) : Interaction{};
      if (!has_interaction(a, b)) {
        i.restitution = t.require_double("restitution");
        i.friction = t.require_double("friction");
        i.rolling_friction = t.require_double("rolling_friction");
      }
      i.restitution = t.get_in_range("restitution", i.restitution, 0.0, 1.0, true, false);
      i.friction = t.get_in_range("friction", i.friction, 0.0, 1e3, false, false);
      i.rolling_friction = t.get_in_range("rolling_friction", i.rolling_friction, 0.0, 1e3, false, false);
      // J/m^3: up to 1e12 (10 x a grain's modulus is far beyond any cohesion measured).
      i.cohesion_energy_density =
          t.get_in_range("cohesion_energy_density", i.cohesion_energy_density, 0.0, 1e12, false, false);
      t.finish();
      interactions_[key(a, b)] = i;
    }
  }
}

}  // namespace helica
