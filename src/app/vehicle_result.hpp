// Steady-state results of a co-simulated vehicle run from its time series: travel velocity by
// a linear fit of position, slip against the no-slip speed, sinkage, motor torque and power.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "analysis/steady_state.hpp"
#include "app/rft_beside_vehicle.hpp"
#include "app/series_record.hpp"
#include "mbd/vehicle_cosim.hpp"

namespace helica {

struct VehicleMotorResult {
  std::string body;
  BodyKind kind = BodyKind::mesh;
  double set_speed = 0;                  // full set speed, rad/s
  double speed = 0, speed_sd = 0;        // joint speed over the window, rad/s
  double torque = 0, torque_sd = 0;      // servo torque, N m
  double power = 0, power_sd = 0;        // W
  double sinkage = 0, sinkage_sd = 0;    // m
  std::optional<double> saturated_fraction;  // of the window at max_motor_torque (absent in older series)
  double saturated_s = 0;                    // at max_motor_torque in all, s
  std::optional<double> no_slip_velocity;    // m/s, advance x |speed|, for bodies with an advance
};

struct VehicleResult {
  bool steady = false;              // forward speed and total power both steady
  double window_start = 0, window_end = 0;  // the averaged span, s
  double velocity = 0;              // slope of the forward position over the span, m/s
  double lateral_velocity = 0;
  double sinkage = 0, sinkage_sd = 0;
  double pitch_deg = 0, roll_deg = 0;
  double total_power = 0, total_power_sd = 0;
  double craft_mass = 0;            // kg
  double bed_surface_z = 0;         // m
  std::vector<VehicleMotorResult> motors;
  SteadyResult steady_velocity, steady_power;
  // With at least one motor that defines an advance: the mean no-slip speed, V / V_ns and the slip.
  std::optional<double> no_slip_velocity, velocity_ratio, slip;
  SteadyOptions criterion;
  std::optional<bool> steady_at_fixed_tolerance;  // with a noise-scaled criterion
  std::string note;
  double motor_saturated_fraction = 0;  // the largest motor's
  std::optional<VehicleRft> rft;        // RFT at the run's operating point
  std::vector<std::string> figures;     // the run's time-series figure, when drawn
  std::string figure_note;              // why it was not
};

// From the record of a run with a VehicleCoSimulator (its vehicle_* and per-motor columns). The
// steady window is where both the forward speed and the total motor power are steady
// (detect_steady); averages cover the last `average_last_s` of it (the record's end when not
// steady, flagged). Velocity = slope of vehicle_forward_m over that span (SPEC section 8);
// slip = 1 - V / (advance * |motor speed|), averaged over motors that define an advance.
// Throws helica::Error for a record too short or without the columns.
VehicleResult vehicle_result(const SeriesRecord& series, const std::vector<VehicleMotorInfo>& motors,
                             const SteadyOptions& steady, double craft_mass_kg, double bed_surface_z);

// summary.json's "vehicle" object, and back (a result passed between processes).
nlohmann::json vehicle_result_json(const VehicleResult& v);
VehicleResult vehicle_result_from_json(const nlohmann::json& j);

}  // namespace helica
