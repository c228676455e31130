// Steady-state results of a co-simulated vehicle run from its time series: travel velocity by
// a linear fit of position, slip against the no-slip speed, sinkage, motor torque and power.
#pragma once

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "analysis/steady_state.hpp"

namespace helica {

struct MotorSummaryInfo {
  std::string body;               // series columns are "<body>_speed_rad_s", ...
  std::string kind;               // "screw", "wheel" or "mesh"
  double advance_per_radian = 0;  // no-slip travel per radian: pitch / 2 pi, or rim radius; 0: none
  double set_speed = 0;           // full set speed, rad/s
};

// Reads series.csv (the vehicle_* and per-motor columns of VehicleCoSimulator). The steady
// window is where both the forward speed and the total motor power are steady
// (detect_steady); averages cover the last `average_last_s` of it (the record's end when
// not steady, flagged). Velocity = slope of vehicle_forward_m over that span (SPEC section 8);
// slip = 1 - V / (advance * |motor speed|), averaged over motors that define an advance.
nlohmann::json vehicle_summary(const std::string& series_path, const std::vector<MotorSummaryInfo>& motors,
                               const SteadyOptions& steady, double craft_mass_kg, double bed_surface_z);

}  // namespace helica
