// RFT analyses built on the plate sum: loads about a spin axis, the study's gamma = 0 screw
// variant, roll-averaged screw curves (slices, N1 vs N2), and the steady rolling wheel.
#pragma once

#include <string>
#include <vector>

#include "geometry/mesh.hpp"
#include "geometry/pose.hpp"
#include "geometry/screw.hpp"
#include "geometry/wheel.hpp"
#include "rft/plates.hpp"
#include "rft/surface.hpp"

namespace helica {

// Rigid motion of a spinning body: world spin axis (unit), spin rate about it (rad/s, right
// hand), velocity of the body origin (m/s).
struct SpinMotion {
  Vec3 axis = Vec3::UnitX();
  double omega = 0.0;
  Vec3 velocity = Vec3::Zero();
  Vec3 angular_velocity() const { return omega * axis; }
};

// A load read in the spin axis' terms. Powers are what the drive must supply against the
// medium: spin power = -(M . a) omega, tow power = -F . V.
struct AxisLoad {
  Vec3 force = Vec3::Zero();
  Vec3 torque = Vec3::Zero();  // about the body origin
  double axial_force = 0.0;    // F . a (screw thrust)
  double axial_torque = 0.0;   // M . a
  double spin_power = 0.0;
  double tow_power = 0.0;
  std::size_t active_plates = 0;
};
AxisLoad axis_load(const RftLoad& load, const SpinMotion& m);

// Axial force per slice: plates binned by the axial coordinate of their point of action,
// (p - origin) . a in [-half_length, half_length] (outside goes to the end slices).
std::vector<double> axial_slices(const std::vector<PlateState>& plates, const Pose& pose,
                                 const Vec3& axis, double half_length, int slices);

// The study's horizontal-screw reduction (SPEC 6): every submerged leading plate pushes
// grains along the axis at gamma = 0 with beta = the tilt of its normal from the axis,
// beta = acos|n . a| in [0, pi/2]. Thrust_i = zeta alpha_thrust(beta) (int depth dA), along
// -sign(n . a) a (the reaction to pushing grains along the normal); outward_i = zeta
// alpha_outward(beta) (int depth dA), directed radially away from the axis.
struct StudyScrewLoad {
  double thrust = 0.0;          // N along +a
  double outward = 0.0;         // N, scalar sum (the study's "outward force")
  Vec3 outward_vector = Vec3::Zero();  // N, vector sum of the radial contributions
  std::vector<double> slice_thrust;
  std::size_t plates = 0;
};
StudyScrewLoad study_screw_load(const RftBody& body, const Pose& pose, const SpinMotion& m,
                                const FreeSurface& surface, const RftSettings& s,
                                double half_length, int slices);

// Roll sweep of a screw: the body turned about its axis by roll_k = 2 pi k / steps from the
// given pose (what a spinning screw passes through in one turn). Full RFT on `full_body`,
// study variant on `blade_body` (the blades' zero-thickness mid-surfaces, two-sided).
struct ScrewSweepInput {
  const RftBody* full_body = nullptr;
  const RftBody* blade_body = nullptr;
  Pose pose;
  SpinMotion motion;
  FreeSurface surface = FreeSurface::plane(0.0);
  RftSettings settings;
  double half_length = 0.0;
  int slices = 10;
  int roll_steps = 36;
};
struct ScrewCurve {
  std::vector<double> roll_rad;
  std::vector<AxisLoad> full;
  std::vector<StudyScrewLoad> study;
  // Means over the turn (the steady values of a screw spinning at constant speed).
  AxisLoad full_mean;
  double study_thrust_mean = 0.0, study_outward_mean = 0.0;
  std::vector<double> full_slice_mean, study_slice_mean;
};
ScrewCurve screw_roll_sweep(const ScrewSweepInput& in);

// f(roll) + f(roll + pi) on a sweep with an even step count: the shifted N1 + N1 sum.
std::vector<double> half_turn_shifted_sum(const std::vector<double>& curve);

// Turn average of a body spinning at omega (rad/s, right hand about `axis`, unit) about the
// world line through axis_point while that line moves at `velocity`: the body at `pose` turned
// about the line by 2 pi k / roll_steps, k = 0 .. roll_steps - 1, each pose's plate sum added
// and the sum divided by roll_steps. What a screw driven at a constant speed feels over a turn.
struct SpinRollAverage {
  Vec3 force = Vec3::Zero();  // N, world
  double axial_torque = 0.0;  // N m, the medium's torque about the spin line (M . a)
};
SpinRollAverage spin_roll_average(const RftEvaluator& evaluator, const Pose& pose, const Vec3& axis,
                                  const Vec3& axis_point, double omega, const Vec3& velocity,
                                  const FreeSurface& surface, int roll_steps);

// Steady rolling wheel. The axle is the spin axis a; it travels along d = sign(omega) a x z
// at V = (1 - slip) |omega| R (R = rim radius). Sinkage is the depth of the rim's lowest
// point below the surface at the wheel's (x, y): centre z = h(x, y) + R - sinkage. Loads are
// averaged over roll_steps roll angles spanning one grouser pitch (one evaluation for a
// plain wheel, which every roll angle sees alike).
struct WheelInput {
  const RftBody* body = nullptr;
  WheelParams wheel;
  Pose pose;      // orientation and x, y; z is set from the sinkage
  Vec3 axis = Vec3::UnitY();
  double omega = 0.0;
  FreeSurface surface = FreeSurface::plane(0.0);
  RftSettings settings;
  int roll_steps = 8;
};
struct WheelState {
  double slip = 0.0, sinkage = 0.0, speed = 0.0;
  Vec3 force = Vec3::Zero();
  double drawbar_pull = 0.0;   // F . d, N (positive: the wheel pulls)
  double vertical_load = 0.0;  // F_z, N (what the soil carries)
  double lateral_force = 0.0;  // F . a, N
  double motor_torque = 0.0;   // -(M . a), N m
  double power = 0.0;          // motor_torque * omega, W
  double tow_power = 0.0;      // -F . V, W
};
WheelState wheel_rolling(const WheelInput& in, double slip, double sinkage);
// Sinkage at which the wheel carries `load` (N) at this slip, by bracketing and bisection to
// 1e-7 m. Throws helica::Error when even the buried wheel cannot carry it.
WheelState wheel_equilibrium(const WheelInput& in, double slip, double load);
Vec3 wheel_travel_direction(const Vec3& axis, double omega);

}  // namespace helica
