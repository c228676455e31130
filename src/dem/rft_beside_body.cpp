#include "dem/rft_beside_body.hpp"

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

nlohmann::json rft_beside_body(const DemSetup& setup, const MeshBodySpec& body, double surface_z) {
  const auto skipped = [](const std::string& reason) { return nlohmann::json{{"status", "skipped"}, {"reason", reason}}; };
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
  // As the DEM's power: the spin drive's (-(M . a) omega); towing is reported apart.
  const double power = -turn.axial_torque * omega;
  return {{"status", "ok"},
          {"model", "treers2021"},
          {"medium", medium.medium},
          {"zeta_N_m3", settings.zeta},
          {"zeta_note", medium.zeta_note},
          {"roll_steps", kRollSteps},
          {"surface_z_m", surface_z},
          {"rpm", motion.rpm},
          {"thrust_N", turn.force.dot(axis)},
          {"vertical_force_N", turn.force.z()},
          {"force_N", {turn.force.x(), turn.force.y(), turn.force.z()}},
          {"axis_torque_N_m", turn.axial_torque},
          {"power_W", power},
          {"tow_power_W", -turn.force.dot(motion.velocity)},
          {"note", "quasi-static RFT: the loads do not depend on the speed (the power scales with it); the body "
                   "is at its start pose in an undisturbed bed, against a flat surface at the bed's mean height"}};
}

}  // namespace helica
