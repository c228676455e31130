// Steady-state summary of the loads on the mesh bodies of a DEM run (SPEC S1, section 8): axial
// thrust, vertical force, axis torque, drive power and mean force per axial slice, from the run's record.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "analysis/steady_state.hpp"
#include "app/rft_beside_body.hpp"
#include "app/series_record.hpp"
#include "core/types.hpp"
#include "dem/model.hpp"

namespace helica {

struct BodyLoadSummary {
  std::string name;
  Vec3 axis = Vec3::UnitZ();       // world spin axis the thrust is measured along (unit)
  Vec3 axis_point = Vec3::Zero();  // world point on it at the start of the motion, m
  double rpm = 0;                  // prescribed full speed
  bool coupled = false;  // moved by a co-simulation (vehicle): rpm is not its speed
  double motion_start = 0;         // series time at which the motion started, s
  SteadyResult thrust;             // force of the grains on the body along `axis`, N
  SteadyResult vertical_force;     // world z component of that force (up positive), N
  SteadyResult axis_torque;  // grains' torque about the spin axis, N m (< 0 resists positive spin)
  SteadyResult power;        // drive power the motor delivers, W
  // Body-frame axial force per slice, averaged over the same samples as the thrust mean.
  std::vector<double> slice_mean_axial;
  double slice_axial_min = 0, slice_axial_max = 0;  // body-frame slice bounds along the axis, m
  std::optional<RftBesideBody> rft;  // RFT beside a prescribed body (none for a coupled one)
  bool steady() const {
    return thrust.steady && vertical_force.steady && axis_torque.steady && power.steady;
  }
  // Names of the quantities that are not steady ("thrust", "vertical_force", "axis_torque",
  // "power"; empty when all are).
  std::vector<std::string> unsteady_quantities() const;
};

// One summary per body of `bodies`, from the columns the run job records for it (<name>_fx_N,
// ..., <name>_axis_torque_Nm, <name>_power_W, <name>_slice<i>_axial_N). Rows before the body's
// motion_start are left out (the motion clock starts with the run). Throws naming the missing
// column when the record does not belong to these bodies.
std::vector<BodyLoadSummary> summarise_body_loads(const SeriesRecord& series, const std::vector<MeshBodySpec>& bodies,
                                                  const SteadyOptions& options);

// {"axis": [...], "rpm", "motion_start_s", "steady", "thrust": steady_to_json(N), "vertical_force",
//  "axis_torque" (N_m), "power" (W), "slices": {...}, "rft"} for summary.json's results.bodies.<name>.
nlohmann::json body_load_summary_json(const BodyLoadSummary& s);

// Human-readable lines (one per quantity, then the slices and RFT), each starting with `indent`.
std::string format_body_load_summary(const BodyLoadSummary& s, const std::string& indent);

}  // namespace helica
