#include "mbd/vehicle_cosim.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>

#include <fmt/format.h>
#include <mujoco/mujoco.h>

#include "core/error.hpp"
#include "core/units.hpp"
#include "dem/world.hpp"

namespace helica {

namespace {

std::string num(double v) { return fmt::format("{:.17g}", v); }
std::string vec(const Vec3& v) { return fmt::format("{:.17g} {:.17g} {:.17g}", v.x(), v.y(), v.z()); }

std::string inertial_box(const BoxMass& b) {
  return fmt::format(R"(<inertial pos="0 0 0" mass="{}" diaginertia="{}"/>)", num(b.mass), vec(b.inertia()));
}

}  // namespace

std::string vehicle_mjcf(const CraftSpec& spec, const DemSetup& setup) {
  const double dt = setup.model.settings.time_step * spec.coupling_interval;
  std::string xml;
  xml += "<mujoco model=\"helica_vehicle\">\n";
  // Inertias are given explicitly (from the meshes); contacts with the ground are the DEM's.
  xml += "  <compiler angle=\"radian\" inertiafromgeom=\"false\"/>\n";
  xml += fmt::format("  <option timestep=\"{}\" gravity=\"{}\" integrator=\"Euler\">\n", num(dt),
                     vec(setup.model.settings.gravity));
  xml += "    <flag contact=\"disable\"/>\n  </option>\n  <worldbody>\n";
  xml += fmt::format("    <body name=\"chassis\" pos=\"{}\">\n{}      {}\n", vec(spec.chassis_position),
                     spec.fixed ? "" : "      <freejoint name=\"chassis_free\"/>\n", inertial_box(spec.chassis));
  if (spec.weight_box) {
    xml += fmt::format("      <body name=\"weight_box\" pos=\"{}\">{}</body>\n", vec(spec.weight_box->offset),
                       inertial_box(*spec.weight_box));
  }
  for (const MotorSpec& m : spec.motors) {
    const MeshBodySpec& mb = setup.model.mesh_bodies[m.mesh_body];
    if (mb.name == "chassis" || mb.name == "weight_box" || mb.name == "world") {
      throw Error(fmt::format("body name '{}' is reserved for the generated vehicle; rename the [[bodies]] entry",
                              mb.name));
    }
    const Quat& q = mb.initial_pose.orientation;
    const Mat3& i = m.mass.inertia;
    xml += fmt::format("      <body name=\"{}\" pos=\"{}\" quat=\"{} {} {} {}\">\n", mb.name,
                       vec(mb.initial_pose.position - spec.chassis_position), num(q.w()), num(q.x()), num(q.y()),
                       num(q.z()));
    xml += fmt::format("        <joint name=\"{}\" type=\"hinge\" pos=\"{}\" axis=\"{}\"/>\n", m.joint,
                       vec(m.axis_point_body), vec(m.axis_body));
    xml += fmt::format("        <inertial pos=\"{}\" mass=\"{}\" fullinertia=\"{} {} {} {} {} {}\"/>\n",
                       vec(m.mass.centre), num(m.mass.mass), num(i(0, 0)), num(i(1, 1)), num(i(2, 2)), num(i(0, 1)),
                       num(i(0, 2)), num(i(1, 2)));
    xml += "      </body>\n";
  }
  for (const AttachedSpec& a : spec.attached) {
    const MeshBodySpec& mb = setup.model.mesh_bodies[a.mesh_body];
    const Quat& q = mb.initial_pose.orientation;
    const Mat3& i = a.mass.inertia;
    xml += fmt::format("      <body name=\"{}\" pos=\"{}\" quat=\"{} {} {} {}\">\n", mb.name,
                       vec(mb.initial_pose.position - spec.chassis_position), num(q.w()), num(q.x()), num(q.y()),
                       num(q.z()));
    xml += fmt::format("        <inertial pos=\"{}\" mass=\"{}\" fullinertia=\"{} {} {} {} {} {}\"/>\n",
                       vec(a.mass.centre), num(a.mass.mass), num(i(0, 0)), num(i(1, 1)), num(i(2, 2)), num(i(0, 1)),
                       num(i(0, 2)), num(i(1, 2)));
    xml += "      </body>\n";
  }
  xml += "    </body>\n  </worldbody>\n</mujoco>\n";
  return xml;
}

VehicleCoSimulator::VehicleCoSimulator(CraftSpec spec, const DemSetup& setup)
    : spec_(std::move(spec)),
      system_(spec_.mjcf_file.empty() ? MujocoSystem::from_xml(vehicle_mjcf(spec_, setup), "generated vehicle")
                                      : MujocoSystem::from_file(spec_.mjcf_file)),
      dem_time_step_(setup.model.settings.time_step) {
  // The DEM's gravity and step govern both sides, whatever a user MJCF says.
  system_.set_timestep(dem_time_step_ * spec_.coupling_interval);
  system_.set_gravity(setup.model.settings.gravity);
  chassis_ = system_.body_id(spec_.chassis_body);
  const mjModel* m = system_.model();
  // Parts: the motors' bodies first, then the attached ones (same order as their arrays).
  for (const MotorSpec& mo : spec_.motors) part_mesh_body_.push_back(mo.mesh_body);
  for (const AttachedSpec& a : spec_.attached) part_mesh_body_.push_back(a.mesh_body);
  for (std::size_t p = 0; p < part_mesh_body_.size(); ++p) {
    const MeshBodySpec& mb = setup.model.mesh_bodies[part_mesh_body_[p]];
    body_.push_back(system_.body_id(mb.name));
    const mjtNum* ip = m->body_ipos + 3 * body_.back();
    com_body_.emplace_back(ip[0], ip[1], ip[2]);
    part_mesh_.push_back(mb.mesh);
    double r = 0;
    for (const Vec3& v : mb.mesh->vertices) r = std::max(r, v.norm());
    bound_radius_.push_back(r);
  }
  for (const MotorSpec& mo : spec_.motors) {
    dof_.push_back(system_.hinge_dof(mo.joint));
    envelope_radius_.push_back(mo.envelope_radius(*setup.model.mesh_bodies[mo.mesh_body].mesh));
  }
  const std::size_t n = spec_.motors.size();
  integral_.assign(n, 0.0);
  torque_.assign(n, 0.0);
  saturated_s_.assign(n, 0.0);
  sum_force_.assign(body_.size(), Vec3::Zero());
  sum_torque_.assign(body_.size(), Vec3::Zero());
  motor_info_.reserve(n);
  for (const MotorSpec& mo : spec_.motors) {
    const MeshBodySpec& mb = setup.model.mesh_bodies[mo.mesh_body];
    // No-slip advance per radian: a screw moves one pitch per turn, a wheel rolls on its rim.
    double advance = 0;
    if (mb.shape_kind == BodyKind::screw) advance = mb.pitch / (2 * kPi);
    if (mb.shape_kind == BodyKind::wheel) advance = mb.rim_radius;
    motor_info_.push_back({mb.name, mb.shape_kind, advance, mo.omega()});
  }
}

double VehicleCoSimulator::motor_speed(std::size_t i) const { return system_.dof_velocity(dof_[i]); }
double VehicleCoSimulator::multibody_time() const { return system_.time(); }

void VehicleCoSimulator::hand_poses(DemWorld& world) {
  for (std::size_t i = 0; i < body_.size(); ++i) {
    world.set_mesh_body_kinematics(part_mesh_body_[i], system_.body_kinematics(body_[i]));
  }
}

std::optional<double> VehicleCoSimulator::depth_past_wall(std::size_t i, const BodyKinematics& k, const Wall& w,
                                                          double slack) const {
  const Mat3 rot = k.orientation.toRotationMatrix();
  const double reach = bound_radius_[i] + slack;
  if (w.kind == Wall::Kind::plane) {
    const double centre = (k.position - w.point).dot(w.normal);
    if (centre > reach) return std::nullopt;
    const Vec3 n_body = rot.transpose() * w.normal;
    double lowest = 1e300;
    for (const Vec3& v : part_mesh_[i]->vertices) lowest = std::min(lowest, v.dot(n_body));
    return -(centre + lowest);
  }
  const Vec3 d0 = k.position - w.point;
  if ((d0 - d0.dot(w.axis) * w.axis).norm() + reach < w.radius) return std::nullopt;
  double farthest = 0;
  for (const Vec3& v : part_mesh_[i]->vertices) {
    const Vec3 d = d0 + rot * v;
    farthest = std::max(farthest, (d - d.dot(w.axis) * w.axis).norm());
  }
  return farthest - w.radius;
}

void VehicleCoSimulator::check_container(const DemWorld& world, bool starting) const {
  if (!spec_.container_guard) return;
  for (std::size_t i = 0; i < body_.size(); ++i) {
    const BodyKinematics k = system_.body_kinematics(body_[i]);
    for (const Wall& w : world.model().walls) {
      // Depth of the part's farthest point past the wall (> 0: crossed).
      const double depth = depth_past_wall(i, k, w, 0.0).value_or(0.0);
      if (depth > 0) {
        const MeshBodySpec& mb = world.model().mesh_bodies[part_mesh_body_[i]];
        if (starting) {
          throw Error(fmt::format("vehicle body '{}' starts {:.3g} mm past the container wall '{}': walls hold "
                                  "grains, not vehicle bodies; move the craft ([[bodies]] pose, [vehicle.chassis] "
                                  "position) or enlarge the [container] ([vehicle] container_guard = false if the "
                                  "craft is meant to be outside the bed)",
                                  mb.name, 1e3 * depth, w.name));
        }
        throw SimulationError(fmt::format(
            "vehicle body '{}' reached {:.3g} mm past the container wall '{}' at t = {:.6g} s (driving time "
            "{:.6g} s): walls hold grains, not vehicle bodies, so the run is no longer physical. Give the "
            "craft more bed (a deeper [bed] fill_height, a longer [container]) or a shorter [simulation] "
            "duration ([vehicle] container_guard = false if the craft is meant to leave the bed)",
            mb.name, 1e3 * depth, w.name, world.state().time, world.state().time - start_time_));
      }
    }
  }
}

std::string VehicleCoSimulator::end_reason(const DemWorld& world) const {
  const double margin = spec_.end_of_bed_margin;
  if (!(margin > 0)) return {};
  // The end ahead: the plane walls that face the craft in the direction it has moved since the
  // start along its forward direction (normals point into the container). Not the wall behind
  // it (a craft starts near it to have the most bed), the sides, the floor or a lid. The
  // direction counts once the craft has travelled the margin itself: the first steps' settling
  // may go either way.
  const double moved = (system_.subtree_com(chassis_) - start_com_).dot(start_forward_);
  if (!(std::abs(moved) >= margin)) return {};
  const Vec3 ahead = moved > 0 ? start_forward_ : Vec3(-start_forward_);
  for (std::size_t i = 0; i < body_.size(); ++i) {
    const BodyKinematics k = system_.body_kinematics(body_[i]);
    for (const Wall& w : world.model().walls) {
      if (w.kind != Wall::Kind::plane || !(w.normal.dot(ahead) < -0.5)) continue;
      const std::optional<double> depth = depth_past_wall(i, k, w, margin);
      if (!depth || *depth <= -margin) continue;
      return fmt::format("vehicle body '{}' came within {:.3g} mm of the container wall '{}' (end_of_bed_margin "
                         "{:.3g} mm) at t = {:.6g} s, after {:.6g} s of driving: the end of the bed",
                         world.model().mesh_bodies[part_mesh_body_[i]].name, std::max(0.0, -1e3 * *depth), w.name,
                         1e3 * margin, world.state().time, world.state().time - start_time_);
    }
  }
  return {};
}

void VehicleCoSimulator::start(DemWorld& world, double bed_surface_z) {
  bed_surface_ = bed_surface_z;
  start_time_ = world.state().time;
  system_.data()->time = 0;
  system_.forward();
  // Frames and centres of mass must be the same points on both sides.
  const double tol = spec_.mjcf_file.empty() ? 1e-9 : 1e-6;
  for (std::size_t i = 0; i < body_.size(); ++i) {
    const MeshBodySpec& mb = world.model().mesh_bodies[part_mesh_body_[i]];
    const BodyKinematics k = system_.body_kinematics(body_[i]);
    const double dp = (k.position - mb.initial_pose.position).norm();
    const double dq = (k.orientation.coeffs() - mb.initial_pose.orientation.coeffs()).norm();
    const double dq_flip = (k.orientation.coeffs() + mb.initial_pose.orientation.coeffs()).norm();
    if (dp > tol || std::min(dq, dq_flip) > tol) {
      throw Error(fmt::format("{}: body '{}' starts at ({:.6g}, {:.6g}, {:.6g}) in the multibody model but at "
                              "({:.6g}, {:.6g}, {:.6g}) in [[bodies]] pose (or turned differently); make them agree",
                              system_.name(), mb.name, k.position.x(), k.position.y(), k.position.z(),
                              mb.initial_pose.position.x(), mb.initial_pose.position.y(),
                              mb.initial_pose.position.z()));
    }
    const double dc = (system_.body_com(body_[i]) - k.pose().to_world(com_body_[i])).norm();
    if (dc > tol) throw Error(fmt::format("{}: centre of mass of '{}' disagrees between the sides", system_.name(), mb.name));
  }
  const double craft_mass = system_.subtree_mass(chassis_);
  const double h = dem_time_step_ * spec_.coupling_interval;
  for (std::size_t i = 0; i < dof_.size(); ++i) {
    // PI loop, critically damped with time constant tau for the inertia the motor drives when
    // its part grips the ground: the part's own axial inertia plus its share of the craft's
    // mass at the envelope radius (a wheel or screw that grips carries the craft along). The
    // gain is capped where the explicit step would lose stability for the part alone.
    const double own = system_.dof_inertia(dof_[i]);
    const double carried = craft_mass / static_cast<double>(dof_.size()) * envelope_radius_[i] * envelope_radius_[i];
    const double inertia = own + carried;
    const double tau = spec_.servo_time_constant;
    kp_.push_back(std::min(2.0 * inertia / tau, 0.5 * own / h));
    ki_.push_back(kp_.back() / (2.0 * tau));
  }
  start_com_ = system_.subtree_com(chassis_);
  const Mat3 r = Quat(system_.data()->xquat[4 * chassis_], system_.data()->xquat[4 * chassis_ + 1],
                      system_.data()->xquat[4 * chassis_ + 2], system_.data()->xquat[4 * chassis_ + 3])
                     .normalized()
                     .toRotationMatrix();
  start_forward_ = r * spec_.forward;
  start_lateral_ = r * Vec3::UnitZ().cross(spec_.forward).normalized();
  accumulated_ = 0;
  hand_poses(world);
  check_container(world, true);
}

void VehicleCoSimulator::before_step(DemWorld& world) {
  if (accumulated_ != 0) return;
  system_.step1();
  hand_poses(world);
  check_container(world, false);
}

void VehicleCoSimulator::after_step(const DemWorld& world) {
  for (std::size_t i = 0; i < body_.size(); ++i) {
    const MeshBodyLoads& l = world.body_loads()[part_mesh_body_[i]];
    const Vec3 com = l.kinematics.pose().to_world(com_body_[i]);
    sum_force_[i] += l.loads.force_world();
    sum_torque_[i] += l.loads.torque_world(com);
  }
  if (++accumulated_ < spec_.coupling_interval) return;
  const double inv = 1.0 / accumulated_;
  for (std::size_t i = 0; i < body_.size(); ++i) {
    system_.set_body_wrench(body_[i], inv * sum_force_[i], inv * sum_torque_[i]);
    sum_force_[i].setZero();
    sum_torque_[i].setZero();
  }
  accumulated_ = 0;
  servo_and_integrate();
}

void VehicleCoSimulator::servo_and_integrate() {
  const double h = dem_time_step_ * spec_.coupling_interval;
  const double t = system_.time();
  for (std::size_t i = 0; i < dof_.size(); ++i) {
    const double error = spec_.motors[i].set_speed(t) - system_.dof_velocity(dof_[i]);
    const double next_integral = integral_[i] + error * h;
    double tq = kp_[i] * error + ki_[i] * next_integral;
    const double limit = spec_.max_motor_torque;
    if (limit > 0 && std::abs(tq) > limit) {
      tq = std::copysign(limit, tq);  // saturated: hold the integral (no wind-up)
      saturated_s_[i] += h;
    } else {
      integral_[i] = next_integral;
    }
    torque_[i] = tq;
    system_.set_dof_force(dof_[i], tq);
  }
  system_.step2();
}

namespace {
// First value of a saved vehicle state: five values per motor; the older tag, four (no
// saturated time), is still read.
constexpr double kStateTag = 20261224.0;
constexpr double kStateTagFourPerMotor = 20261213.0;
}

std::string VehicleCoSimulator::save_state() const {
  std::vector<double> s = {kStateTag, static_cast<double>(body_.size()), static_cast<double>(accumulated_),
                           bed_surface_, start_time_};
  for (const Vec3& v : {start_com_, start_forward_, start_lateral_}) s.insert(s.end(), {v.x(), v.y(), v.z()});
  for (std::size_t i = 0; i < body_.size(); ++i) {
    s.insert(s.end(), {sum_force_[i].x(), sum_force_[i].y(), sum_force_[i].z(), sum_torque_[i].x(),
                       sum_torque_[i].y(), sum_torque_[i].z()});
  }
  for (std::size_t i = 0; i < dof_.size(); ++i) {
    s.insert(s.end(), {integral_[i], torque_[i], kp_[i], ki_[i], saturated_s_[i]});
  }
  const std::vector<double> mj = system_.save_state();
  s.insert(s.end(), mj.begin(), mj.end());
  return std::string(reinterpret_cast<const char*>(s.data()), s.size() * sizeof(double));
}

void VehicleCoSimulator::restore(DemWorld& world, const std::string& bytes) {
  const std::size_t n = dof_.size(), parts = body_.size();
  if (bytes.size() % sizeof(double) != 0 || bytes.size() < 14 * sizeof(double)) {
    throw Error("checkpoint holds no vehicle state (was it written by a run without [vehicle]?)");
  }
  std::vector<double> s(bytes.size() / sizeof(double));
  std::memcpy(s.data(), bytes.data(), bytes.size());
  const std::size_t per_motor = s[0] == kStateTagFourPerMotor ? 4 : 5;
  const std::size_t head = 5 + 9 + 6 * parts + per_motor * n;
  if ((s[0] != kStateTag && s[0] != kStateTagFourPerMotor) || s[1] != static_cast<double>(parts) ||
      s.size() < head) {
    throw Error("checkpoint's vehicle state does not match this vehicle (different motors)");
  }
  accumulated_ = static_cast<int>(s[2]);
  bed_surface_ = s[3];
  start_time_ = s[4];
  start_com_ = Vec3(s[5], s[6], s[7]);
  start_forward_ = Vec3(s[8], s[9], s[10]);
  start_lateral_ = Vec3(s[11], s[12], s[13]);
  kp_.assign(n, 0);
  ki_.assign(n, 0);
  for (std::size_t i = 0; i < parts; ++i) {
    const double* p = s.data() + 14 + 6 * i;
    sum_force_[i] = Vec3(p[0], p[1], p[2]);
    sum_torque_[i] = Vec3(p[3], p[4], p[5]);
  }
  for (std::size_t i = 0; i < n; ++i) {
    const double* p = s.data() + 14 + 6 * parts + per_motor * i;
    integral_[i] = p[0];
    torque_[i] = p[1];
    kp_[i] = p[2];
    ki_[i] = p[3];
    saturated_s_[i] = per_motor > 4 ? p[4] : 0.0;
  }
  system_.restore_state(std::vector<double>(s.begin() + static_cast<long>(head), s.end()));
  // Mid-interval the derived quantities of step1 are needed again; they follow from the state.
  if (accumulated_ != 0) system_.step1();
  (void)world;  // the bodies' poses and velocities come back with the DEM state itself
}

std::vector<std::string> VehicleCoSimulator::series_columns() const {
  std::vector<std::string> c = {"vehicle_x_m",         "vehicle_y_m",         "vehicle_z_m",
                                "vehicle_forward_m",   "vehicle_lateral_m",   "vehicle_v_forward_m_s",
                                "vehicle_v_lateral_m_s", "vehicle_v_vertical_m_s", "vehicle_pitch_deg",
                                "vehicle_roll_deg",    "vehicle_sinkage_m"};
  for (const auto& info : motor_info_) {
    for (const char* q :
         {"speed_rad_s", "set_speed_rad_s", "motor_torque_Nm", "motor_power_W", "sinkage_m", "motor_saturated_s"}) {
      c.push_back(fmt::format("{}_{}", info.body, q));
    }
  }
  for (const auto& a : spec_.attached) c.push_back(a.body + "_sinkage_m");
  return c;
}

void VehicleCoSimulator::append_series(const DemWorld& world, std::vector<double>& row) const {
  (void)world;
  system_.refresh_kinematics();
  const Vec3 com = system_.view_subtree_com(chassis_);
  const Vec3 v = system_.view_com_velocity(chassis_);
  const BodyKinematics ck = system_.view_body_kinematics(chassis_);
  const Vec3 fwd = ck.orientation * spec_.forward;
  const Vec3 lat = ck.orientation * Vec3::UnitZ().cross(spec_.forward).normalized();
  const Vec3 d = com - start_com_;
  const Vec3 up = Vec3::UnitZ();
  const Vec3 fwd_level = (fwd - fwd.dot(up) * up).normalized();
  const Vec3 lat_level = up.cross(fwd_level);
  // Sinkage: depth of a part's lowest point below the undisturbed surface. Motors' bodies use
  // their envelope of revolution (radius to the farthest vertex from the spin axis), attached
  // parts their lowest vertex.
  std::vector<double> sink(body_.size());
  for (std::size_t i = 0; i < body_.size(); ++i) {
    const BodyKinematics k = system_.view_body_kinematics(body_[i]);
    double lowest = 0;
    if (i < dof_.size()) {
      const Vec3 a = k.pose().to_world(spec_.motors[i].axis_point_body);
      const Vec3 u = k.orientation * spec_.motors[i].axis_body;
      lowest = a.z() - envelope_radius_[i] * std::sqrt(std::max(0.0, 1.0 - u.z() * u.z()));
    } else {
      lowest = 1e300;
      for (const Vec3& v : part_mesh_[i]->vertices) lowest = std::min(lowest, k.pose().to_world(v).z());
    }
    sink[i] = bed_surface_ - lowest;
  }
  const std::size_t count = dof_.empty() ? body_.size() : dof_.size();  // motors, else attached parts
  double mean_sink = 0;
  for (std::size_t i = 0; i < count; ++i) mean_sink += sink[i] / static_cast<double>(count);
  const double deg = kDegreesPerRadian;
  row.insert(row.end(), {com.x(), com.y(), com.z(), d.dot(start_forward_), d.dot(start_lateral_), v.dot(fwd_level),
                         v.dot(lat_level), v.z(), deg * std::asin(std::clamp(fwd.z(), -1.0, 1.0)),
                         deg * std::asin(std::clamp(lat.z(), -1.0, 1.0)), mean_sink});
  const double t = system_.time();
  for (std::size_t i = 0; i < dof_.size(); ++i) {
    const double w = system_.dof_velocity(dof_[i]);
    row.insert(row.end(), {w, spec_.motors[i].set_speed(t), torque_[i], torque_[i] * w, sink[i], saturated_s_[i]});
  }
  for (std::size_t i = dof_.size(); i < body_.size(); ++i) row.push_back(sink[i]);
}

}  // namespace helica
