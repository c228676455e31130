// Prescribed rigid-body motion of DEM geometry (motors at a set speed, towing): spin about an
// axis at a given RPM with an optional linear ramp, plus translation, in closed form in time.
#pragma once

#include "core/types.hpp"
#include "core/units.hpp"
#include "geometry/pose.hpp"

namespace helica {

class ConfigTable;

// Spin at omega(t) = s(t) * rpm * 2 pi / 60 about the world line through axis_point along
// axis_world (right-handed: positive rpm turns counter-clockwise seen from the axis tip), and
// translation at s(t) * velocity, where the ramp factor s(t) = min(t / ramp_time, 1) (s = 1
// at once when ramp_time = 0). The axis is carried along by the translation. t is the time
// since the motion started; before that (t < 0) the body rests at its initial pose.
struct PrescribedMotion {
  Vec3 axis_world = Vec3::UnitZ();  // unit
  Vec3 axis_point = Vec3::Zero();   // world point on the spin axis at t = 0, m
  double rpm = 0;                   // signed, revolutions per minute
  double ramp_time = 0;             // s, linear ramp of both spin and translation
  Vec3 velocity = Vec3::Zero();     // translation at full speed, m/s

  double omega() const { return rpm_to_rad_s(rpm); }  // full-speed spin rate, rad/s
};

// Reads [motion]: rpm (default 0), ramp_time (s, default 0: rotation starts instantly, as the
// study did), velocity = [vx, vy, vz] (m/s, default 0), axis = [x, y, z] (world direction,
// default: the body spin axis as placed by the pose), axis_point = [x, y, z] (world point,
// default: pose.position, the body-frame origin). Calls finish(); errors name file and key.
PrescribedMotion read_motion(const ConfigTable& motion_table, const Pose& pose,
                             const Vec3& spin_axis_body);

// Pose and velocities at time t. position / velocity are those of the body-frame origin
// (Pose::position), angular_velocity is in the world frame.
struct BodyKinematics {
  Vec3 position = Vec3::Zero();
  Quat orientation = Quat::Identity();
  Vec3 velocity = Vec3::Zero();
  Vec3 angular_velocity = Vec3::Zero();

  Pose pose() const { return Pose{position, orientation}; }
  // Velocity of the material point now at world position x: v + omega x (x - position).
  Vec3 point_velocity(const Vec3& x) const {
    return velocity + angular_velocity.cross(x - position);
  }
};

// Ramp integral: the distance factor S(t) = integral_0^t s(u) du, i.e. t^2 / (2 T) during the
// ramp and t - T / 2 after it (0 for t <= 0). The spin angle is omega() * S(t).
double ramp_integral(double ramp_time, double t);
double ramp_factor(double ramp_time, double t);

// Spin rate (rad/s, signed about axis_world) and the point on the spin axis at time t, for the
// drive power (BodyLoadAccumulator::drive_power) and the torque about the moving axis.
double omega_at(const PrescribedMotion& motion, double t);
Vec3 axis_point_at(const PrescribedMotion& motion, double t);

// Closed form in t (no step-by-step accumulation), so that a restart at any time reproduces
// the same pose: angle = omega() * S(t), orientation = R(angle) * initial.orientation,
// position = a(t) + R(angle) (initial.position - axis_point), a(t) = axis_point + velocity S(t).
BodyKinematics evaluate_motion(const PrescribedMotion& motion, const Pose& initial, double t);

// Kinematics `tau` seconds after `k` at constant velocities: the origin moves at k.velocity and
// the body turns at k.angular_velocity about it (exact rotation). Co-simulated bodies move this
// way between two coupling exchanges (docs/mbd.md); velocities are returned unchanged.
BodyKinematics extrapolate_kinematics(const BodyKinematics& k, double tau);

}  // namespace helica
