// Resistive force theory beside a DEM run's prescribed mesh bodies (the S1 thrust stand): the
// RFT loads of each body at its placed pose, spun and moved as prescribed, in the run's medium.
#pragma once

#include <string>

#include <nlohmann/json.hpp>

#include "core/types.hpp"
#include "dem/model.hpp"
#include "dem/setup.hpp"

namespace helica {

// The RFT medium of a DEM config: its one grain material's RFT zeta scaled to the gravity
// (zeta x g / 9.81: RFT's stresses are hydrostatic-like), or why RFT has none (skip_reason
// non-empty: a mixture of grain materials, a material without an RFT zeta, no gravity).
struct RftMedium {
  std::string medium;
  double zeta = 0;     // N/m^3 at this gravity
  double gravity = 0;  // m/s^2
  std::string zeta_note;  // how zeta was made, for the summaries
  std::string skip_reason;
};
RftMedium rft_medium_of(const DemSetup& setup);

// Turn-averaged RFT loads (Treers 2021 form, Li 2013 generic coefficients) of one prescribed
// body, or why RFT was not applied (ok false, reason set).
struct RftBesideBody {
  bool ok = false;
  std::string reason;  // when skipped
  std::string medium;
  double zeta = 0;     // N/m^3
  std::string zeta_note;
  int roll_steps = 0;
  double surface_z = 0;         // m, the flat surface RFT stands the body against
  double rpm = 0;
  double thrust = 0;            // N, force along the spin axis, as the DEM's thrust
  double vertical_force = 0;    // N
  Vec3 force = Vec3::Zero();    // N, world
  double axis_torque = 0;       // N m
  double power = 0;             // W, the spin drive's
  double tow_power = 0;         // W, -F . v of the travel
};

// `body` at its initial pose (as placed in the bed), spinning at its full prescribed speed about
// its motion axis and moving at its prescribed velocity, against a flat surface at surface_z.
// Skipped for a coupled body, no mesh, no spin or travel, no RFT medium, no surface height.
RftBesideBody rft_beside_body(const DemSetup& setup, const MeshBodySpec& body, double surface_z);

// {"status": "ok", "thrust_N", "vertical_force_N", "axis_torque_N_m", "power_W", ...} or
// {"status": "skipped", "reason": ...}, as summary.json's results.bodies.<name>.rft.
nlohmann::json rft_beside_body_json(const RftBesideBody& r);

}  // namespace helica
