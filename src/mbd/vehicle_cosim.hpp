// The MBD-DEM coupling for one vehicle: MuJoCo integrates the craft under gravity, motor
// servos and the grains' loads, and hands the motors' bodies their poses every coupling step.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "dem/cosim.hpp"
#include "dem/setup.hpp"
#include "mbd/mujoco_system.hpp"
#include "mbd/vehicle_spec.hpp"

namespace helica {

// The MJCF text of a generated vehicle (chassis with free joint, optional welded weight box,
// one hinge child per motor placed at its body's initial pose), gravity and time step set.
std::string vehicle_mjcf(const CraftSpec& spec, const DemSetup& setup);

// A motor as the vehicle's results see it: series columns are "<body>_speed_rad_s", ...
struct VehicleMotorInfo {
  std::string body;
  BodyKind kind = BodyKind::mesh;
  double advance_per_radian = 0;  // no-slip travel per radian: pitch / 2 pi, or rim radius; 0: none
  double set_speed = 0;           // full set speed, rad/s
};

// Coupling scheme (docs/mbd.md): at the start of each interval of k = coupling_interval DEM
// steps the multibody pose and velocity of every motor body go to the DEM, whose geometry then
// moves at those constant velocities for k steps while the contact loads (force, and torque
// about the body's COM) are averaged; the servos set their torques from the joint speeds and
// MuJoCo integrates the interval (one step of k dt) with the averaged loads.
class VehicleCoSimulator final : public CoSimulator {
 public:
  VehicleCoSimulator(CraftSpec spec, const DemSetup& setup);

  void start(DemWorld& world, double bed_surface_z) override;
  void restore(DemWorld& world, const std::string& saved_state) override;
  std::string save_state() const override;
  void before_step(DemWorld& world) override;
  void after_step(const DemWorld& world) override;
  std::string end_reason(const DemWorld& world) const override;  // CraftSpec::end_of_bed_margin
  std::vector<std::string> series_columns() const override;
  void append_series(const DemWorld& world, std::vector<double>& row) const override;

  const CraftSpec& spec() const { return spec_; }
  const MujocoSystem& system() const { return system_; }
  // Per motor, the servo torque applied over the last multibody step, N m (on the body).
  const std::vector<double>& motor_torques() const { return torque_; }
  // Per motor, the time its servo spent at max_motor_torque since the start, s (speed not held).
  const std::vector<double>& motor_saturated_seconds() const { return saturated_s_; }
  double motor_speed(std::size_t motor) const;  // joint speed relative to the chassis, rad/s
  double multibody_time() const;                // s since the run started
  const std::vector<VehicleMotorInfo>& motor_info() const { return motor_info_; }
  double craft_mass() const { return system_.subtree_mass(chassis_); }  // kg, the chassis' subtree
  double bed_surface() const { return bed_surface_; }  // the undisturbed surface height, m

 private:
  void hand_poses(DemWorld& world);
  // Walls hold grains only: a vehicle part that reaches past one (a craft that digs through a
  // shallow bed's floor, or drives into an end wall) makes the run unphysical, so the run stops
  // with a SimulationError naming the part, the wall and the time; a part across a wall at the
  // start is a configuration error (helica::Error).
  void check_container(const DemWorld& world, bool starting) const;
  // How far part i's farthest point lies past wall w at pose k (> 0: crossed; < 0: the gap), or
  // nothing when its bounding sphere keeps more than `slack` from the wall.
  std::optional<double> depth_past_wall(std::size_t i, const BodyKinematics& k, const Wall& w, double slack) const;
  void servo_and_integrate();

  CraftSpec spec_;
  MujocoSystem system_;
  double dem_time_step_ = 0;
  int chassis_ = -1;
  // Parts: the motors' bodies (index = motor), then the attached bodies.
  std::vector<std::size_t> part_mesh_body_;  // DemModel::mesh_bodies index per part
  std::vector<std::shared_ptr<const TriangleMesh>> part_mesh_;
  std::vector<int> body_;         // MuJoCo body per part
  std::vector<int> dof_;          // hinge dof per motor
  std::vector<Vec3> com_body_;    // COM of each part in its frame (MuJoCo's)
  std::vector<double> envelope_radius_;  // largest vertex distance from the spin axis, m
  std::vector<double> bound_radius_;     // largest vertex distance from the body origin, m
  std::vector<double> kp_, ki_;   // servo gains, N m s and N m
  std::vector<VehicleMotorInfo> motor_info_;
  // Mutable coupling state (checkpointed).
  double bed_surface_ = 0;
  double start_time_ = 0;         // DEM time at which the run (and the multibody clock) started
  Vec3 start_com_ = Vec3::Zero(); // craft COM at the start
  Vec3 start_forward_ = Vec3::UnitX(), start_lateral_ = Vec3::UnitY();  // world, at the start
  std::vector<double> integral_;  // servo speed-error integrals, rad
  std::vector<double> torque_;    // last servo torques, N m
  std::vector<double> saturated_s_;  // multibody time each servo spent at max_motor_torque, s
  std::vector<Vec3> sum_force_, sum_torque_;
  int accumulated_ = 0;           // DEM steps summed in this interval
};

}  // namespace helica
