#include "dem/contact_models.hpp"

namespace helica {

namespace {

constexpr RollingModel kRollingModels[] = {RollingModel::constant_torque, RollingModel::none};
constexpr CohesionModel kCohesionModels[] = {CohesionModel::none, CohesionModel::sjkr};

}  // namespace

const char* rolling_model_name(RollingModel m) {
  switch (m) {
    case RollingModel::none: return "none";
    case RollingModel::constant_torque: return "constant_torque";
  }
  return "?";
}

const char* cohesion_model_name(CohesionModel m) {
  switch (m) {
    case CohesionModel::none: return "none";
    case CohesionModel::sjkr: return "sjkr";
  }
  return "?";
}

std::optional<RollingModel> rolling_model_named(std::string_view name) {
  for (RollingModel m : kRollingModels) {
    if (name == rolling_model_name(m)) return m;
  }
  return std::nullopt;
}

std::optional<CohesionModel> cohesion_model_named(std::string_view name) {
  for (CohesionModel m : kCohesionModels) {
    if (name == cohesion_model_name(m)) return m;
  }
  return std::nullopt;
}

std::vector<std::string> rolling_model_names() {
  std::vector<std::string> out;
  for (RollingModel m : kRollingModels) out.emplace_back(rolling_model_name(m));
  return out;
}

std::vector<std::string> cohesion_model_names() {
  std::vector<std::string> out;
  for (CohesionModel m : kCohesionModels) out.emplace_back(cohesion_model_name(m));
  return out;
}

}  // namespace helica
