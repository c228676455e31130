#include "materials/gravity.hpp"

#include <fmt/format.h>

#include "core/text.hpp"
#include "io/config.hpp"

namespace helica {

namespace {
struct Preset {
  const char* name;
  double g;
};
constexpr Preset kPresets[] = {{"earth", 9.81}, {"moon", 1.62}, {"mars", 3.71}, {"ceres", 0.27}};
}  // namespace

std::optional<double> gravity_preset(std::string_view name) {
  for (const auto& p : kPresets) {
    if (name == p.name) return p.g;
  }
  return std::nullopt;
}

std::vector<std::string> gravity_preset_names() {
  std::vector<std::string> out;
  for (const auto& p : kPresets) out.emplace_back(p.name);
  return out;
}

Vec3 gravity_from_config(const ConfigTable& table, std::string_view key) {
  if (!table.has(key)) return Vec3(0, 0, -9.81);
  if (table.is_string(key)) {
    const std::string name = table.get_string(key, "");
    if (auto g = gravity_preset(name)) return Vec3(0, 0, -*g);
    const std::string hint = closest_match(name, gravity_preset_names());
    table.fail(key, fmt::format("unknown gravity preset '{}'{} (presets: earth, moon, mars, ceres; "
                                "or a magnitude in m/s^2, or [gx, gy, gz])",
                                name, hint.empty() ? "" : fmt::format(", did you mean '{}'?", hint)));
  }
  if (table.is_array(key)) {
    const Vec3 g = table.get_vec3(key, Vec3::Zero());
    if (!(g.norm() <= 1000.0)) {
      table.fail(key, fmt::format("gravity magnitude must be in [0, 1000] m/s^2, got |[{}, {}, {}]| = {:.4g}", g.x(),
                                  g.y(), g.z(), g.norm()));
    }
    return g;
  }
  const double g = table.get_double(key, 9.81);
  if (!(g >= 0.0) || g > 1000.0) table.fail(key, fmt::format("gravity magnitude must be in [0, 1000] m/s^2, got {}", g));
  return Vec3(0, 0, -g);
}

}  // namespace helica
