// The [vehicle] section of a config: craft mass and the motor speeds to run, read with the
// usual key checks. Shared by the scaling laws (design files) and the simulation side.
#pragma once

#include <string>
#include <vector>

namespace helica {

class ConfigTable;

struct VehicleSpec {
  double mass = 0.0;           // total craft mass, kg (key "mass")
  std::vector<double> omega;   // motor speeds, rad/s (key "rpm" in rev/min, or "omega_rad_s")
  std::string name;            // optional label (key "name")
};

// Reads [vehicle] and calls finish(). `mass` is required and > 0; the speed list may be empty but
// every entry must be > 0, and only one of "rpm" / "omega_rad_s" may be given.
VehicleSpec read_scaling_vehicle(const ConfigTable& vehicle);

}  // namespace helica
