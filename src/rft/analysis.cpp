#include "rft/analysis.hpp"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>

#include "core/error.hpp"
#include "rft/alpha.hpp"

namespace helica {

AxisLoad axis_load(const RftLoad& load, const SpinMotion& m) {
  AxisLoad a;
  a.force = load.force;
  a.torque = load.torque;
  a.axial_force = load.force.dot(m.axis);
  a.axial_torque = load.torque.dot(m.axis);
  // + 0.0: a body at rest reports 0 W, not -0 W.
  a.spin_power = -a.axial_torque * m.omega + 0.0;
  a.tow_power = -load.force.dot(m.velocity) + 0.0;
  a.active_plates = load.active_plates;
  return a;
}

namespace {

int slice_of(double s, double half_length, int slices) {
  if (!(half_length > 0.0)) return 0;
  const int k = static_cast<int>(std::floor((s + half_length) / (2.0 * half_length) * slices));
  return std::clamp(k, 0, slices - 1);
}

void accumulate(AxisLoad& sum, const AxisLoad& x, double w) {
  sum.force += w * x.force;
  sum.torque += w * x.torque;
  sum.axial_force += w * x.axial_force;
  sum.axial_torque += w * x.axial_torque;
  sum.spin_power += w * x.spin_power;
  sum.tow_power += w * x.tow_power;
}

}  // namespace

std::vector<double> axial_slices(const std::vector<PlateState>& plates, const Pose& pose,
                                 const Vec3& axis, double half_length, int slices) {
  std::vector<double> out(static_cast<std::size_t>(std::max(slices, 1)), 0.0);
  for (const auto& p : plates) {
    if (!p.leading) continue;
    const double s = (p.point - pose.position).dot(axis);
    out[slice_of(s, half_length, static_cast<int>(out.size()))] += p.force.dot(axis);
  }
  return out;
}

StudyScrewLoad study_screw_load(const RftBody& body, const Pose& pose, const SpinMotion& m,
                                const FreeSurface& surface, const RftSettings& s,
                                double half_length, int slices) {
  StudyScrewLoad out;
  out.slice_thrust.assign(static_cast<std::size_t>(std::max(slices, 1)), 0.0);
  const TriangleMesh& mesh = body.mesh();
  const Mat3 R = pose.orientation.toRotationMatrix();
  const Vec3 omega = m.angular_velocity();
  for (std::size_t t = 0; t < mesh.size(); ++t) {
    if (!(body.area(t) > 0.0)) continue;
    const Vec3 p0 = R * mesh.vertex(t, 0) + pose.position;
    const Vec3 p1 = R * mesh.vertex(t, 1) + pose.position;
    const Vec3 p2 = R * mesh.vertex(t, 2) + pose.position;
    const SubmergedPart part =
        submerged_part(p0, p1, p2, surface.depth(p0), surface.depth(p1), surface.depth(p2));
    if (!(part.depth_area > 0.0)) continue;
    const Vec3 centroid = (p0 + p1 + p2) / 3.0;
    const Vec3 v = m.velocity + omega.cross(centroid - pose.position);
    if (!(v.norm() > 0.0)) continue;
    Vec3 n = R * body.normal(t);
    if (body.two_sided() && n.dot(v) < 0.0) n = -n;
    if (!(n.dot(v) > s.lead_tolerance * v.norm())) continue;
    const double na = n.dot(m.axis);
    const double beta = std::acos(std::min(1.0, std::abs(na)));
    const double scale = s.zeta * part.depth_area;
    // A face parallel to the axis has no axial sense to push grains along; the study's
    // reduction gives it no thrust.
    const double thrust = na == 0.0 ? 0.0 : -std::copysign(1.0, na) * scale *
                                                  rft_alpha_thrust_gamma0(s.coefficients, beta);
    const double outward = scale * rft_alpha_outward_gamma0(s.coefficients, beta);
    const Vec3 point = part.moment / part.depth_area;
    Vec3 radial = (point - pose.position) - (point - pose.position).dot(m.axis) * m.axis;
    if (radial.norm() > 0.0) radial.normalize();
    out.thrust += thrust;
    out.outward += outward;
    out.outward_vector += outward * radial;
    out.slice_thrust[slice_of((point - pose.position).dot(m.axis), half_length,
                              static_cast<int>(out.slice_thrust.size()))] += thrust;
    out.plates += 1;
  }
  return out;
}

ScrewCurve screw_roll_sweep(const ScrewSweepInput& in) {
  if (in.roll_steps < 1) throw Error(fmt::format("RFT roll sweep: roll_steps must be >= 1, got {}", in.roll_steps));
  ScrewCurve c;
  const int slices = std::max(in.slices, 1);
  c.full_slice_mean.assign(slices, 0.0);
  c.study_slice_mean.assign(slices, 0.0);
  const double w = 1.0 / in.roll_steps;
  std::vector<PlateState> plates;
  std::optional<RftEvaluator> ev;
  if (in.full_body) ev.emplace(*in.full_body, in.settings);
  for (int k = 0; k < in.roll_steps; ++k) {
    const double roll = 2.0 * kPi * k / in.roll_steps;
    Pose pose = in.pose;
    pose.orientation = Quat(Eigen::AngleAxisd(roll, in.motion.axis)) * in.pose.orientation;
    c.roll_rad.push_back(roll);
    if (ev) {
      const RftLoad L = ev->evaluate(pose, in.motion.velocity, in.motion.angular_velocity(),
                                     in.surface, &plates);
      const AxisLoad a = axis_load(L, in.motion);
      c.full.push_back(a);
      accumulate(c.full_mean, a, w);
      const auto sl = axial_slices(plates, pose, in.motion.axis, in.half_length, slices);
      for (int i = 0; i < slices; ++i) c.full_slice_mean[i] += w * sl[i];
    }
    if (in.blade_body) {
      const StudyScrewLoad st = study_screw_load(*in.blade_body, pose, in.motion, in.surface,
                                                 in.settings, in.half_length, slices);
      c.study.push_back(st);
      c.study_thrust_mean += w * st.thrust;
      c.study_outward_mean += w * st.outward;
      for (int i = 0; i < slices; ++i) c.study_slice_mean[i] += w * st.slice_thrust[i];
    }
  }
  return c;
}

SpinRollAverage spin_roll_average(const RftEvaluator& evaluator, const Pose& pose, const Vec3& axis,
                                  const Vec3& axis_point, double omega, const Vec3& velocity,
                                  const FreeSurface& surface, int roll_steps) {
  if (roll_steps < 1) throw Error(fmt::format("RFT spin average: roll_steps must be >= 1, got {}", roll_steps));
  const Vec3 spin = omega * axis;
  SpinRollAverage out;
  for (int k = 0; k < roll_steps; ++k) {
    const Quat roll(Eigen::AngleAxisd(2.0 * kPi * k / roll_steps, axis));
    Pose p;
    p.orientation = (roll * pose.orientation).normalized();
    p.position = axis_point + roll * (pose.position - axis_point);
    // Velocity of the body origin: the line's travel plus the spin about the line.
    const Vec3 v_origin = velocity + spin.cross(p.position - axis_point);
    const RftLoad load = evaluator.evaluate(p, v_origin, spin, surface);
    out.force += load.force;
    // About the spin line (the evaluator gives the torque about the body origin).
    out.axial_torque += (load.torque + (p.position - axis_point).cross(load.force)).dot(axis);
  }
  out.force /= roll_steps;
  out.axial_torque /= roll_steps;
  return out;
}

std::vector<double> half_turn_shifted_sum(const std::vector<double>& curve) {
  const std::size_t n = curve.size();
  if (n % 2 != 0) throw Error(fmt::format("half-turn shift needs an even number of roll steps, got {}", n));
  std::vector<double> out(n);
  for (std::size_t k = 0; k < n; ++k) out[k] = curve[k] + curve[(k + n / 2) % n];
  return out;
}

Vec3 wheel_travel_direction(const Vec3& axis, double omega) {
  Vec3 d = axis.cross(Vec3::UnitZ());
  if (!(d.norm() > 1e-9)) throw Error("RFT wheel: the axle must not be vertical");
  d.normalize();
  return omega < 0.0 ? Vec3(-d) : d;
}

WheelState wheel_rolling(const WheelInput& in, double slip, double sinkage) {
  if (!in.body) throw Error("RFT wheel: no body");
  if (!(slip > -1.0 && slip <= 1.0)) throw Error(fmt::format("RFT wheel: slip must be in (-1, 1], got {}", slip));
  const double R = in.wheel.radius();
  const Vec3 d = wheel_travel_direction(in.axis, in.omega);
  WheelState st;
  st.slip = slip;
  st.sinkage = sinkage;
  st.speed = (1.0 - slip) * std::abs(in.omega) * R;
  const Vec3 V = st.speed * d;
  Pose pose = in.pose;
  pose.position.z() = in.surface.height(pose.position.x(), pose.position.y()) + R - sinkage;
  const bool plain = in.wheel.grousers == GrouserType::none || in.wheel.grouser_count <= 0;
  const int steps = plain ? 1 : std::max(in.roll_steps, 1);
  const double period = plain ? 2.0 * kPi : 2.0 * kPi / in.wheel.grouser_count;
  RftEvaluator ev(*in.body, in.settings);
  Vec3 F = Vec3::Zero();
  double axial_torque = 0.0;
  for (int k = 0; k < steps; ++k) {
    Pose p = pose;
    p.orientation = Quat(Eigen::AngleAxisd(period * k / steps, in.axis)) * pose.orientation;
    const RftLoad L = ev.evaluate(p, V, in.omega * in.axis, in.surface);
    F += L.force / steps;
    axial_torque += L.torque.dot(in.axis) / steps;
  }
  st.force = F;
  st.drawbar_pull = F.dot(d);
  st.vertical_load = F.z();
  st.lateral_force = F.dot(in.axis);
  st.motor_torque = -axial_torque;
  st.power = st.motor_torque * in.omega;
  st.tow_power = -F.dot(V);
  return st;
}

WheelState wheel_equilibrium(const WheelInput& in, double slip, double load) {
  if (!(load > 0.0)) throw Error(fmt::format("RFT wheel: load must be > 0 N, got {}", load));
  const double R = in.wheel.radius();
  const double buried = 2.0 * R + 2.0 * in.wheel.grouser_height;
  double lo = 0.0;
  WheelState low = wheel_rolling(in, slip, lo);
  if (low.vertical_load >= load) return low;  // grousers alone carry it at zero rim sinkage
  double hi = 0.05 * R;
  WheelState high = wheel_rolling(in, slip, hi);
  while (high.vertical_load < load) {
    lo = hi;
    if (hi >= buried) {
      throw Error(fmt::format("RFT wheel: cannot carry {} N even buried to {:.4g} m (carries {:.4g} N "
                              "at slip {}); the medium is too weak for this load", load, hi,
                              high.vertical_load, slip));
    }
    hi = std::min(2.0 * hi, buried);
    high = wheel_rolling(in, slip, hi);
  }
  for (int it = 0; it < 200 && hi - lo > 1e-7; ++it) {
    const double mid = 0.5 * (lo + hi);
    const WheelState s = wheel_rolling(in, slip, mid);
    if (s.vertical_load < load) {
      lo = mid;
    } else {
      hi = mid;
      high = s;
    }
  }
  return wheel_rolling(in, slip, 0.5 * (lo + hi));
}

}  // namespace helica
