#include "app/rft_beside_vehicle.hpp"

#include "analysis/steady_json.hpp"
#include "app/vehicle_result.hpp"

#include <cmath>

#include <fmt/format.h>

#include "core/error.hpp"
#include "app/rft_beside_body.hpp"
#include "core/units.hpp"
#include "rft/analysis.hpp"
#include "rft/coefficients.hpp"
#include "rft/surface.hpp"

namespace helica {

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
    if (mb.shape_kind != BodyKind::screw || !mb.mesh) continue;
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

VehicleRft rft_beside_vehicle_run(const RftBesideInputs& in, const VehicleResult& run) {
  const auto skipped = [](const std::string& reason) {
    VehicleRft r;
    r.reason = reason;
    return r;
  };
  if (!in.skip_reason.empty()) return skipped(in.skip_reason);
  if (run.motors.size() != in.screws.size()) return skipped("the run's summary lacks per-motor results");
  RftCraftState state;
  for (const VehicleMotorResult& m : run.motors) {
    state.sinkage.push_back(m.sinkage);
    // The measured mean speed, with the sign of the set speed (the servo turns it that way).
    state.omega.push_back(std::copysign(std::abs(m.speed), m.set_speed));
  }
  state.pitch_rad = deg_to_rad(run.pitch_deg);
  state.velocity = run.velocity;
  const double surface = run.bed_surface_z;
  const double no_slip = run.no_slip_velocity.value_or(std::nan(""));
  const double mass = run.craft_mass;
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
  VehicleRft r;
  r.status = "ok";
  r.medium = in.medium;
  r.zeta = settings.zeta;
  r.zeta_note = in.zeta_note;
  r.roll_steps = roll_steps;
  r.sinkage = state.sinkage;
  r.pitch_deg = rad_to_deg(state.pitch_rad);
  r.velocity = state.velocity;
  r.weight = mass * in.gravity;
  r.forward_force = at.forward_force;
  r.vertical_force = at.vertical_force;
  r.lateral_force = at.lateral_force;
  r.power = at.power;
  r.screw_forward_force = at.screw_forward_force;
  r.screw_power = at.screw_power;
  const double dem_power = run.total_power;
  if (std::isfinite(dem_power) && dem_power != 0) r.power_error = at.power / dem_power - 1.0;
  if (const std::optional<double> v = craft.free_velocity(state, no_slip)) {
    RftCraftState free = state;
    free.velocity = *v;
    const RftCraftLoads there = craft.loads(free);
    r.free_velocity = *v;
    r.free_slip = 1.0 - *v / no_slip;
    r.free_power = there.power;
    r.free_vertical_force = there.vertical_force;
    if (state.velocity != 0) r.free_velocity_error = *v / state.velocity - 1.0;
  } else {
    r.free_velocity_note = "the screws' RFT forward force does not change sign between -1 and 2 no-slip speeds";
  }
  return r;
}

VehicleRft vehicle_rft_from_json(const nlohmann::json& j) {
  VehicleRft r;
  r.status = j.at("status").get<std::string>();
  if (r.status != "ok") {
    r.reason = j.value("reason", std::string());
    return r;
  }
  r.medium = j.at("medium").get<std::string>();
  r.zeta = json_number(j, "zeta_N_m3");
  r.zeta_note = j.at("zeta_note").get<std::string>();
  r.roll_steps = j.at("roll_steps").get<int>();
  for (const auto& v : j.at("sinkage_m")) r.sinkage.push_back(v.is_null() ? std::nan("") : v.get<double>());
  r.pitch_deg = json_number(j, "pitch_deg");
  r.velocity = json_number(j, "velocity_m_s");
  r.weight = json_number(j, "weight_N");
  r.forward_force = json_number(j, "forward_force_N");
  r.vertical_force = json_number(j, "vertical_force_N");
  r.lateral_force = json_number(j, "lateral_force_N");
  r.power = json_number(j, "power_W");
  for (const auto& v : j.at("screw_forward_force_N")) r.screw_forward_force.push_back(v.is_null() ? std::nan("") : v.get<double>());
  for (const auto& v : j.at("screw_power_W")) r.screw_power.push_back(v.is_null() ? std::nan("") : v.get<double>());
  if (j.contains("power_error")) r.power_error = json_number(j, "power_error");
  if (j.contains("free_velocity_m_s")) {
    r.free_velocity = json_number(j, "free_velocity_m_s");
    r.free_slip = json_number(j, "free_slip");
    r.free_power = json_number(j, "free_power_W");
    r.free_vertical_force = json_number(j, "free_vertical_force_N");
    if (j.contains("free_velocity_error")) r.free_velocity_error = json_number(j, "free_velocity_error");
  } else {
    r.free_velocity_note = j.value("free_velocity_note", std::string());
  }
  return r;
}

nlohmann::json vehicle_rft_json(const VehicleRft& r) {
  if (r.status != "ok") return {{"status", r.status}, {"reason", r.reason}};
  nlohmann::json j{{"status", "ok"},
                   {"model", "treers2021"},
                   {"medium", r.medium},
                   {"zeta_N_m3", r.zeta},
                   {"zeta_note", r.zeta_note},
                   {"roll_steps", r.roll_steps},
                   {"sinkage_m", r.sinkage},
                   {"pitch_deg", r.pitch_deg},
                   {"velocity_m_s", r.velocity},
                   {"weight_N", r.weight},
                   {"forward_force_N", r.forward_force},
                   {"forward_force_over_weight", r.forward_force / r.weight},
                   {"vertical_force_N", r.vertical_force},
                   {"vertical_force_over_weight", r.vertical_force / r.weight},
                   {"lateral_force_N", r.lateral_force},
                   {"power_W", r.power},
                   {"screw_forward_force_N", r.screw_forward_force},
                   {"screw_power_W", r.screw_power}};
  if (r.power_error) j["power_error"] = *r.power_error;
  if (r.free_velocity) {
    j["free_velocity_m_s"] = *r.free_velocity;
    j["free_slip"] = *r.free_slip;
    j["free_power_W"] = *r.free_power;
    j["free_vertical_force_N"] = *r.free_vertical_force;
    if (r.free_velocity_error) j["free_velocity_error"] = *r.free_velocity_error;
  } else {
    j["free_velocity_note"] = r.free_velocity_note;
  }
  j["note"] =
      "RFT (quasi-static, each plate alone) at the DEM run's mean sinkage, pitch, speed and motor speeds on a flat "
      "surface at the undisturbed bed height: forward_force is what RFT says the screws push the craft with there (the "
      "DEM craft's is ~0 at steady speed), vertical_force what it says the medium carries (DEM: the weight), power the "
      "motors' spin power; free_velocity the speed at which RFT's forward force is zero at that sinkage and pitch";
  return j;
}

}  // namespace helica
