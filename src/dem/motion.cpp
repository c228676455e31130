#include "dem/motion.hpp"

#include <fmt/format.h>

#include <cmath>

#include "io/config.hpp"

namespace helica {

PrescribedMotion read_motion(const ConfigTable& table, const Pose& pose,
                             const Vec3& spin_axis_body) {
  PrescribedMotion m;
  m.rpm = table.get_double("rpm", 0.0);
  if (!std::isfinite(m.rpm)) table.fail("rpm", "must be a finite number of revolutions per minute");
  m.ramp_time = table.get_double("ramp_time", 0.0);
  if (!(m.ramp_time >= 0.0) || !std::isfinite(m.ramp_time)) {
    table.fail("ramp_time", fmt::format("must be a time >= 0 in seconds, got {}", m.ramp_time));
  }
  m.velocity = table.get_vec3("velocity", Vec3::Zero());
  if (!m.velocity.allFinite()) table.fail("velocity", "must be three finite speeds in m/s");
  if (table.has("axis")) {
    const Vec3 axis = table.require_vec3("axis");
    if (!(axis.norm() > 1e-12) || !axis.allFinite())
      table.fail("axis", "must be a non-zero finite direction");
    m.axis_world = axis.normalized();
  } else {
    if (!(spin_axis_body.norm() > 1e-12))
      table.fail("", "the body has no spin axis: give axis = [x, y, z]");
    m.axis_world = pose.rotate(spin_axis_body).normalized();
  }
  m.axis_point = table.get_vec3("axis_point", pose.position);
  if (!m.axis_point.allFinite()) table.fail("axis_point", "must be a finite point in metres");
  table.finish();
  return m;
}

double ramp_factor(double ramp_time, double t) {
  if (t < 0.0) return 0.0;
  if (ramp_time <= 0.0 || t >= ramp_time) return 1.0;
  return t / ramp_time;
}

double ramp_integral(double ramp_time, double t) {
  if (t <= 0.0) return 0.0;
  if (ramp_time <= 0.0) return t;
  if (t <= ramp_time) return 0.5 * t * t / ramp_time;
  return t - 0.5 * ramp_time;
}

double omega_at(const PrescribedMotion& m, double t) {
  return ramp_factor(m.ramp_time, t) * m.omega();
}

Vec3 axis_point_at(const PrescribedMotion& m, double t) {
  return m.axis_point + ramp_integral(m.ramp_time, t) * m.velocity;
}

BodyKinematics evaluate_motion(const PrescribedMotion& m, const Pose& initial, double t) {
  const double s = ramp_factor(m.ramp_time, t);
  const double big_s = ramp_integral(m.ramp_time, t);
  const Vec3 axis = m.axis_world.normalized();
  const double angle = m.omega() * big_s;
  const Quat turn(Eigen::AngleAxisd(angle, axis));
  const Vec3 axis_now = m.axis_point + big_s * m.velocity;

  BodyKinematics k;
  k.orientation = (turn * initial.orientation).normalized();
  k.position = axis_now + turn * (initial.position - m.axis_point);
  k.angular_velocity = s * m.omega() * axis;
  k.velocity = s * m.velocity + k.angular_velocity.cross(k.position - axis_now);
  return k;
}

BodyKinematics extrapolate_kinematics(const BodyKinematics& k, double tau) {
  BodyKinematics out = k;
  out.position = k.position + tau * k.velocity;
  const Vec3 rot = tau * k.angular_velocity;
  const double angle = rot.norm();
  if (angle > 0) out.orientation = (Quat(Eigen::AngleAxisd(angle, rot / angle)) * k.orientation).normalized();
  return out;
}

}  // namespace helica
