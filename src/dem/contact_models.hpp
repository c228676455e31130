// The contact models a run can choose, registered in one place: each rolling and each cohesion
// model is a type (rolling_models.hpp, cohesion_sjkr.hpp), named here for the config and
// mapped from DemSettings to its type by with_contact_model(), where the force passes pick
// their template instance once per pass.
#pragma once

#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "dem/cohesion_sjkr.hpp"
#include "dem/rolling_models.hpp"

namespace helica {

enum class RollingModel { none, constant_torque };
enum class CohesionModel { none, sjkr };

// Config names ([simulation] rolling_model, cohesion_model) and back.
const char* rolling_model_name(RollingModel m);
const char* cohesion_model_name(CohesionModel m);
std::optional<RollingModel> rolling_model_named(std::string_view name);
std::optional<CohesionModel> cohesion_model_named(std::string_view name);
std::vector<std::string> rolling_model_names();
std::vector<std::string> cohesion_model_names();

// Calls f.template operator()<Rolling, Cohesion>() with the model types of the two settings:
// the one place a new model is added to the dispatch (with its name above).
template <class F>
decltype(auto) with_contact_model(RollingModel rolling, CohesionModel cohesion, F&& f) {
  const auto with_cohesion = [&]<class Rolling>() -> decltype(auto) {
    switch (cohesion) {
      case CohesionModel::sjkr: return f.template operator()<Rolling, CohesionSjkrModel>();
      case CohesionModel::none: break;
    }
    return f.template operator()<Rolling, CohesionNoneModel>();
  };
  switch (rolling) {
    case RollingModel::constant_torque: return with_cohesion.template operator()<RollingConstantTorqueModel>();
    case RollingModel::none: break;
  }
  return with_cohesion.template operator()<RollingNoneModel>();
}

}  // namespace helica
