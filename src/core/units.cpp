#include "core/units.hpp"

namespace helica {

std::vector<double> rpm_to_rad_s(const std::vector<double>& rpm) {
  std::vector<double> out;
  out.reserve(rpm.size());
  for (double v : rpm) out.push_back(rpm_to_rad_s(v));
  return out;
}

std::vector<double> rad_s_to_rpm(const std::vector<double>& omega) {
  std::vector<double> out;
  out.reserve(omega.size());
  for (double v : omega) out.push_back(rad_s_to_rpm(v));
  return out;
}

namespace {

struct LengthUnit {
  const char* name;
  double metres;
};
constexpr LengthUnit kLengthUnits[] = {{"m", 1.0}, {"cm", 0.01}, {"mm", 0.001}, {"in", 0.0254}};

}  // namespace

std::optional<double> metres_per_length_unit(std::string_view unit) {
  for (const LengthUnit& u : kLengthUnits) {
    if (unit == u.name) return u.metres;
  }
  return std::nullopt;
}

const std::vector<std::string>& length_unit_names() {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> n;
    for (const LengthUnit& u : kLengthUnits) n.emplace_back(u.name);
    return n;
  }();
  return names;
}

}  // namespace helica
