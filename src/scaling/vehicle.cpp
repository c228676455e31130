#include "scaling/vehicle.hpp"

#include <fmt/format.h>

#include "core/types.hpp"
#include "core/units.hpp"
#include "io/config.hpp"

namespace helica {

VehicleSpec read_scaling_vehicle(const ConfigTable& t) {
  VehicleSpec v;
  v.name = t.get_string("name", "");
  v.mass = t.require_positive("mass");
  if (t.has("rpm") && t.has("omega_rad_s")) t.fail("omega_rad_s", "give either 'rpm' or 'omega_rad_s', not both");
  const bool rpm = t.has("rpm");
  const char* key = rpm ? "rpm" : "omega_rad_s";
  for (double w : t.get_doubles(key)) {
    if (!(w > 0.0)) t.fail(key, fmt::format("every speed must be > 0, got {}", w));
    // rev/min is the unit of the study's tables; inside everything is rad/s.
    v.omega.push_back(rpm ? rpm_to_rad_s(w) : w);
  }
  t.finish();
  return v;
}

}  // namespace helica
