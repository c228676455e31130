// Resistive force theory beside a co-simulated screw craft: the RFT loads of its screws at the
// DEM run's operating point (sinkage, pitch, speed, spin) and the RFT's own free-running speed.
#pragma once

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "dem/setup.hpp"
#include "mbd/vehicle_spec.hpp"
#include "rft/plates.hpp"

namespace helica {

// One driven screw: its mesh and axis in the body frame, its pose at the run's start.
struct RftCraftScrew {
  std::string body;
  std::shared_ptr<const TriangleMesh> mesh;
  Vec3 axis_body = Vec3::UnitZ();
  Vec3 axis_point_body = Vec3::Zero();
  Pose start_pose;
  double envelope_radius = 0;  // farthest vertex from the axis, m (the sinkage's envelope)
};

// The craft's state RFT is evaluated at: every screw placed so that its envelope's lowest point
// is `sinkage` below the flat surface at surface_z (the DEM's sinkage), the craft pitched by
// pitch_rad (nose up positive) about its lateral axis, moving at `velocity` along the level
// forward direction while each screw spins at omega (rad/s, signed about its axis).
struct RftCraftState {
  std::vector<double> sinkage;  // per screw, m
  std::vector<double> omega;    // per screw, rad/s
  double pitch_rad = 0;
  double velocity = 0;          // m/s along forward
};

struct RftCraftLoads {
  double forward_force = 0;   // N, sum of the screws' F . forward (positive: pushes the craft on)
  double vertical_force = 0;  // N, what the medium carries
  double lateral_force = 0;   // N
  double power = 0;           // W, the motors' spin power -(M . a) omega, summed
  std::vector<double> screw_forward_force, screw_power;
};

class RftCraft {
 public:
  RftCraft(std::vector<RftCraftScrew> screws, Vec3 forward, double surface_z, RftSettings settings,
           int roll_steps = 24);
  // Turn-averaged loads (roll_steps roll angles over one turn of each screw).
  RftCraftLoads loads(const RftCraftState& state) const;
  // The speed along forward at which the screws' forward force is zero, everything else as in
  // `state`, by bisection between -1 and +2 times no_slip_speed (> 0); nullopt if no sign
  // change lies in that range.
  std::optional<double> free_velocity(const RftCraftState& state, double no_slip_speed) const;
  std::size_t screws() const { return screws_.size(); }

 private:
  std::vector<RftCraftScrew> screws_;
  std::vector<RftBody> bodies_;
  Vec3 forward_;
  double surface_z_;
  RftSettings settings_;
  int roll_steps_;
};

// What RFT needs of a [vehicle] config, taken when the run is set up: its screws, travel
// direction, medium and gravity; or why RFT does not apply (skip_reason non-empty: no screw
// motors, a mixed medium or one without an RFT zeta, no gravity).
struct RftBesideInputs {
  std::vector<RftCraftScrew> screws;
  Vec3 forward = Vec3::UnitX();
  std::string medium;
  double zeta = 0;     // N/m^3 at this gravity: the medium's Earth value x g / 9.81
  std::string zeta_note;
  double gravity = 0;  // m/s^2
  std::string skip_reason;
};
RftBesideInputs rft_beside_inputs(const DemSetup& setup, const CraftSpec& vehicle);

// RFT beside one finished vehicle run: the loads there and RFT's own free-running speed, or why
// it was not applied (status "skipped", or "failed" when RFT itself threw).
struct VehicleRft {
  std::string status = "skipped";  // "ok", "skipped", "failed"
  std::string reason;
  std::string medium;
  double zeta = 0;  // N/m^3
  std::string zeta_note;
  int roll_steps = 0;
  std::vector<double> sinkage;  // per screw, m
  double pitch_deg = 0, velocity = 0;
  double weight = 0;           // N
  double forward_force = 0;    // N, what RFT says the screws push the craft with
  double vertical_force = 0;   // N, what RFT says the medium carries
  double lateral_force = 0;    // N
  double power = 0;            // W, the motors' spin power
  std::vector<double> screw_forward_force, screw_power;
  std::optional<double> power_error;  // RFT / DEM - 1
  std::optional<double> free_velocity, free_slip, free_power, free_vertical_force, free_velocity_error;
  std::string free_velocity_note;  // when RFT's forward force keeps its sign
};

struct VehicleResult;
// The craft at the run's mean sinkage, pitch, speed and motor speeds.
VehicleRft rft_beside_vehicle_run(const RftBesideInputs& inputs, const VehicleResult& run);
nlohmann::json vehicle_rft_json(const VehicleRft& r);
VehicleRft vehicle_rft_from_json(const nlohmann::json& j);  // back (a result passed between processes)

}  // namespace helica
