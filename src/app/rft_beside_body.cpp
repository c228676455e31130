#include "app/rft_beside_body.hpp"

#include <cmath>
#include <set>

#include <fmt/format.h>

#include "rft/analysis.hpp"
#include "rft/coefficients.hpp"
#include "rft/plates.hpp"
#include "rft/surface.hpp"

namespace helica {

namespace {
constexpr double kEarthGravity = 9.81;  // m/s^2: the gravity RFT's zeta presets were measured in
constexpr int kRollSteps = 24;
}  // namespace

RftMedium rft_medium_of(const DemSetup& setup) {
  RftMedium m;
  m.gravity = setup.model.settings.gravity.norm();
  std::set<std::string> media;
  for (const GrainComponent& c : setup.medium.components) media.insert(setup.model.materials.at(c.material).name);
  if (media.size() != 1) {
    m.skip_reason = "the medium mixes several grain materials; RFT has one zeta per medium";
  } else if (!(m.gravity > 0)) {
    m.skip_reason = "no gravity";
  } else {
    m.medium = *media.begin();
    if (const std::optional<double> zeta = rft_zeta_preset(m.medium)) {
      m.zeta = *zeta * m.gravity / kEarthGravity;
      m.zeta_note = fmt::format("preset {} x g / {} (RFT stresses scale with gravity)", m.medium, kEarthGravity);
    } else {
      m.skip_reason = fmt::format("no RFT zeta for the medium '{}'", m.medium);
    }
  }
  return m;
}

RftBesideBody rft_beside_body(const DemSetup& setup, const MeshBodySpec& body, double surface_z) {
  const auto skipped = [](const std::string& reason) {
    RftBesideBody r;
    r.reason = reason;
    return r;
  };
  if (body.coupled) return skipped("the body is driven by the vehicle (see vehicle.rft)");
  if (!body.mesh) return skipped("the body has no mesh");
  const PrescribedMotion& motion = body.motion;
  if (motion.rpm == 0 && motion.velocity.isZero(0.0)) return skipped("the body neither spins nor moves");
  const RftMedium medium = rft_medium_of(setup);
  if (!medium.skip_reason.empty()) return skipped(medium.skip_reason);
  if (!std::isfinite(surface_z)) return skipped("the bed surface height is not known (a restart of an older run)");
  RftSettings settings;
  settings.coefficients = li2013_generic();
  settings.medium = medium.medium;
  settings.zeta = medium.zeta;
  const RftBody plates(*body.mesh);
  const RftEvaluator evaluator(plates, settings);
  const Vec3 axis = motion.axis_world.normalized();
  const double omega = motion.omega();
  const SpinRollAverage turn = spin_roll_average(evaluator, body.initial_pose, axis, motion.axis_point, omega,
                                                 motion.velocity, FreeSurface::plane(surface_z), kRollSteps);
  RftBesideBody r;
  r.ok = true;
  r.medium = medium.medium;
  r.zeta = settings.zeta;
  r.zeta_note = medium.zeta_note;
  r.roll_steps = kRollSteps;
  r.surface_z = surface_z;
  r.rpm = motion.rpm;
  r.thrust = turn.force.dot(axis);
  r.vertical_force = turn.force.z();
  r.force = turn.force;
  r.axis_torque = turn.axial_torque;
  // As the DEM's power: the spin drive's (-(M . a) omega); towing is reported apart.
  r.power = -turn.axial_torque * omega;
  r.tow_power = -turn.force.dot(motion.velocity);
  return r;
}

nlohmann::json rft_beside_body_json(const RftBesideBody& r) {
  if (!r.ok) return {{"status", "skipped"}, {"reason", r.reason}};
  return {{"status", "ok"},
          {"model", "treers2021"},
          {"medium", r.medium},
          {"zeta_N_m3", r.zeta},
          {"zeta_note", r.zeta_note},
          {"roll_steps", r.roll_steps},
          {"surface_z_m", r.surface_z},
          {"rpm", r.rpm},
          {"thrust_N", r.thrust},
          {"vertical_force_N", r.vertical_force},
          {"force_N", {r.force.x(), r.force.y(), r.force.z()}},
          {"axis_torque_N_m", r.axis_torque},
          {"power_W", r.power},
          {"tow_power_W", r.tow_power},
          {"note", "quasi-static RFT: the loads do not depend on the speed (the power scales with it); the body "
                   "is at its start pose in an undisturbed bed, against a flat surface at the bed's mean height"}};
}

}  // namespace helica
