#include "mbd/rft_beside.hpp"

#include <cmath>

#include <fmt/format.h>

#include "core/error.hpp"
#include "dem/rft_beside_body.hpp"
#include "rft/analysis.hpp"
#include "rft/coefficients.hpp"
#include "rft/surface.hpp"

namespace helica {

namespace {

double number_or_nan(const nlohmann::json& j, const char* key) {
  return j.contains(key) && j[key].is_number() ? j[key].get<double>() : std::nan("");
}

}  // namespace

RftCraft::RftCraft(std::vector<RftCraftScrew> screws, Vec3 forward, double surface_z, RftSettings settings,
                   int roll_steps)
    : screws_(std::move(screws)),
      forward_(forward),
      surface_z_(surface_z),
      settings_(std::move(settings)),
      roll_steps_(roll_steps) {
  if (roll_steps_ < 1) throw Error("RftCraft: roll_steps must be >= 1");
  forward_.z() = 0;
  if (!(forward_.norm() > 0)) throw Error("RftCraft: the forward direction must not be vertical");
  forward_.normalize();
  bodies_.reserve(screws_.size());
  for (const RftCraftScrew& s : screws_) {
    if (!s.mesh) throw Error(fmt::format("RftCraft: screw {} has no mesh", s.body));
    bodies_.emplace_back(*s.mesh);  // RftBody keeps its own copy
  }
}

RftCraftLoads RftCraft::loads(const RftCraftState& state) const {
  if (state.sinkage.size() != screws_.size() || state.omega.size() != screws_.size()) {
    throw Error("RftCraft::loads: one sinkage and one spin rate per screw are needed");
  }
  const Vec3 up = Vec3::UnitZ();
  const Vec3 lateral = up.cross(forward_);
  // Nose up by pitch: the forward direction turns towards +z about forward x up.
  const Quat tilt(Eigen::AngleAxisd(state.pitch_rad, forward_.cross(up).normalized()));
  const FreeSurface surface = FreeSurface::plane(surface_z_);
  RftCraftLoads out;
  for (std::size_t i = 0; i < screws_.size(); ++i) {
    const RftCraftScrew& s = screws_[i];
    Pose pose = s.start_pose;
    pose.orientation = (tilt * pose.orientation).normalized();
    const Vec3 axis = (pose.orientation * s.axis_body).normalized();
    // The axis point where the DEM's sinkage puts it: envelope's lowest point `sinkage` down.
    Vec3 axis_point = pose.to_world(s.axis_point_body);
    const double target_z =
        surface_z_ - state.sinkage[i] + s.envelope_radius * std::sqrt(std::max(0.0, 1.0 - axis.z() * axis.z()));
    pose.position.z() += target_z - axis_point.z();
    axis_point.z() = target_z;
    const RftEvaluator evaluator(bodies_[i], settings_);
    const SpinRollAverage turn = spin_roll_average(evaluator, pose, axis, axis_point, state.omega[i],
                                                   state.velocity * forward_, surface, roll_steps_);
    const Vec3 force = turn.force;
    const double axial_torque = turn.axial_torque;
    const double power = -axial_torque * state.omega[i];
    out.screw_forward_force.push_back(force.dot(forward_));
    out.screw_power.push_back(power);
    out.forward_force += force.dot(forward_);
    out.vertical_force += force.z();
    out.lateral_force += force.dot(lateral);
    out.power += power;
  }
  return out;
}

std::optional<double> RftCraft::free_velocity(const RftCraftState& state, double no_slip_speed) const {
  if (!(no_slip_speed > 0)) return std::nullopt;
  RftCraftState s = state;
  auto forward_at = [&](double v) {
    s.velocity = v;
    return loads(s).forward_force;
  };
  double lo = -no_slip_speed, hi = 2.0 * no_slip_speed;
  double f_lo = forward_at(lo), f_hi = forward_at(hi);
  if (!(f_lo > 0 && f_hi < 0)) return std::nullopt;
  // To 1e-5 of the no-slip speed (0.001 % slip).
  while (hi - lo > 1e-5 * no_slip_speed) {
    const double mid = 0.5 * (lo + hi);
    const double f = forward_at(mid);
    if (f > 0) {
      lo = mid;
      f_lo = f;
    } else {
      hi = mid;
      f_hi = f;
    }
  }
  // Linear between the last bracket's ends.
  return f_lo == f_hi ? 0.5 * (lo + hi) : lo + (hi - lo) * f_lo / (f_lo - f_hi);
}

RftBesideInputs rft_beside_inputs(const DemSetup& setup, const CraftSpec& vehicle) {
  RftBesideInputs in;
  in.forward = vehicle.forward;
  in.gravity = setup.model.settings.gravity.norm();
  for (const MotorSpec& m : vehicle.motors) {
    const MeshBodySpec& mb = setup.model.mesh_bodies.at(m.mesh_body);
    if (mb.shape_kind != "screw" || !mb.mesh) continue;
    RftCraftScrew s;
    s.body = m.body;
    s.mesh = mb.mesh;
    s.axis_body = m.axis_body;
    s.axis_point_body = m.axis_point_body;
    s.start_pose = mb.initial_pose;
    s.envelope_radius = m.envelope_radius(*mb.mesh);
    in.screws.push_back(std::move(s));
  }
  // One medium with an RFT zeta (RFT has none for mixtures or media it was not measured in).
  const RftMedium medium = rft_medium_of(setup);
  if (in.screws.empty()) {
    in.skip_reason = "no motor turns a screw";
  } else if (in.screws.size() != vehicle.motors.size()) {
    in.skip_reason = "not every motor turns a screw";
  } else if (!medium.skip_reason.empty()) {
    in.skip_reason = medium.skip_reason;
  } else {
    in.medium = medium.medium;
    in.zeta = medium.zeta;
    in.zeta_note = medium.zeta_note;
  }
  return in;
}

nlohmann::json rft_beside_vehicle_run(const RftBesideInputs& in, const nlohmann::json& run_vehicle) {
  const auto skipped = [](const std::string& reason) { return nlohmann::json{{"status", "skipped"}, {"reason", reason}}; };
  if (!in.skip_reason.empty()) return skipped(in.skip_reason);
  const nlohmann::json motors = run_vehicle.value("motors", nlohmann::json::array());
  if (motors.size() != in.screws.size()) return skipped("the run's summary lacks per-motor results");
  RftCraftState state;
  for (std::size_t i = 0; i < in.screws.size(); ++i) {
    state.sinkage.push_back(number_or_nan(motors[i], "sinkage_m"));
    // The measured mean speed, with the sign of the set speed (the servo turns it that way).
    const double speed = number_or_nan(motors[i], "speed_rad_s");
    const double set = number_or_nan(motors[i], "set_speed_rad_s");
    state.omega.push_back(std::copysign(std::abs(speed), set));
  }
  state.pitch_rad = number_or_nan(run_vehicle, "pitch_deg") * kPi / 180.0;
  state.velocity = number_or_nan(run_vehicle, "velocity_m_s");
  const double surface = number_or_nan(run_vehicle, "bed_surface_z_m");
  const double no_slip = number_or_nan(run_vehicle, "no_slip_velocity_m_s");
  const double mass = number_or_nan(run_vehicle, "craft_mass_kg");
  for (double x : state.sinkage) {
    if (!std::isfinite(x)) return skipped("the run's summary lacks a motor's sinkage");
  }
  for (double x : state.omega) {
    if (!std::isfinite(x)) return skipped("the run's summary lacks a motor's speed");
  }
  if (!std::isfinite(state.pitch_rad) || !std::isfinite(state.velocity) || !std::isfinite(surface) ||
      !std::isfinite(mass)) {
    return skipped("the run's summary lacks the craft's pitch, velocity, surface or mass");
  }
  RftSettings settings;
  settings.coefficients = li2013_generic();
  settings.medium = in.medium;
  settings.zeta = in.zeta;
  const int roll_steps = 24;
  const RftCraft craft(in.screws, in.forward, surface, settings, roll_steps);
  const RftCraftLoads at = craft.loads(state);
  const double weight = mass * in.gravity;
  nlohmann::json j{{"status", "ok"},
                   {"model", "treers2021"},
                   {"medium", in.medium},
                   {"zeta_N_m3", settings.zeta},
                   {"zeta_note", in.zeta_note},
                   {"roll_steps", roll_steps},
                   {"sinkage_m", state.sinkage},
                   {"pitch_deg", state.pitch_rad * 180.0 / kPi},
                   {"velocity_m_s", state.velocity},
                   {"weight_N", weight},
                   {"forward_force_N", at.forward_force},
                   {"forward_force_over_weight", at.forward_force / weight},
                   {"vertical_force_N", at.vertical_force},
                   {"vertical_force_over_weight", at.vertical_force / weight},
                   {"lateral_force_N", at.lateral_force},
                   {"power_W", at.power},
                   {"screw_forward_force_N", at.screw_forward_force},
                   {"screw_power_W", at.screw_power}};
  const double dem_power = number_or_nan(run_vehicle, "total_power_W");
  if (std::isfinite(dem_power) && dem_power != 0) j["power_error"] = at.power / dem_power - 1.0;
  if (const std::optional<double> v = craft.free_velocity(state, no_slip)) {
    RftCraftState free = state;
    free.velocity = *v;
    const RftCraftLoads there = craft.loads(free);
    j["free_velocity_m_s"] = *v;
    j["free_slip"] = 1.0 - *v / no_slip;
    j["free_power_W"] = there.power;
    j["free_vertical_force_N"] = there.vertical_force;
    if (state.velocity != 0) j["free_velocity_error"] = *v / state.velocity - 1.0;
  } else {
    j["free_velocity_note"] = "the screws' RFT forward force does not change sign between -1 and 2 no-slip speeds";
  }
  j["note"] =
      "RFT (quasi-static, each plate alone) at the DEM run's mean sinkage, pitch, speed and motor speeds on a flat "
      "surface at the undisturbed bed height: forward_force is what RFT says the screws push the craft with there (the "
      "DEM craft's is ~0 at steady speed), vertical_force what it says the medium carries (DEM: the weight), power the "
      "motors' spin power; free_velocity the speed at which RFT's forward force is zero at that sinkage and pitch";
  return j;
}

}  // namespace helica
