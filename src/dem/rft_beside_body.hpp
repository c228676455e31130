// Resistive force theory beside a DEM run's prescribed mesh bodies (the S1 thrust stand): the
// RFT loads of each body at its placed pose, spun and moved as prescribed, in the run's medium.
#pragma once

#include <string>

#include <nlohmann/json.hpp>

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

// Turn-averaged RFT loads (Treers 2021 form, Li 2013 generic coefficients, 24 roll angles) of
// `body` at its initial pose (as placed in the bed), spinning at its full prescribed speed about
// its motion axis and moving at its prescribed velocity, against a flat surface at surface_z:
// {"status": "ok", "thrust_N" (force along the spin axis, as the DEM's thrust), "vertical_force_N",
// "axis_torque_N_m", "power_W", ...}, or {"status": "skipped", "reason": ...} (a coupled body,
// no mesh, no spin or travel, no RFT medium, no surface height).
nlohmann::json rft_beside_body(const DemSetup& setup, const MeshBodySpec& body, double surface_z);

}  // namespace helica
