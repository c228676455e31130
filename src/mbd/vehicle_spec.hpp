// What a co-simulated vehicle is made of: a chassis (box mass and inertia, optional weight
// box) carrying motors, each spinning one DEM mesh body at a set speed; read from [vehicle].
#pragma once

#include <cstddef>
#include <optional>
#include <string>
#include <vector>

#include "core/types.hpp"
#include "core/units.hpp"
#include "dem/setup.hpp"
#include "analysis/steady_state.hpp"
#include "geometry/mass_properties.hpp"
#include "geometry/mesh.hpp"

namespace helica {

class ConfigTable;

// One motor: a revolute joint between the chassis and the mesh body `body`, about the body's
// spin axis through its axis point, held at `rpm` by a velocity servo.
struct MotorSpec {
  std::string body;            // name of the [[bodies]] entry it turns
  std::size_t mesh_body = 0;   // index into DemModel::mesh_bodies
  double rpm = 0;              // set speed, signed, right-handed about the body spin axis
  double ramp_time = 0;        // s, linear ramp from 0 to rpm
  double start_time = 0;       // s after the run starts (the craft may settle first)
  SolidMassProperties mass;         // of the part, body frame (mesh volume x density, or scaled)
  std::string joint;           // joint name in the MJCF (generated: "<body>_motor")
  Vec3 axis_body = Vec3::UnitZ();        // joint axis in the body frame (unit)
  Vec3 axis_point_body = Vec3::Zero();   // a point of the joint axis in the body frame, m

  double omega() const { return rpm_to_rad_s(rpm); }
  // Radius of the part's envelope of revolution about the joint axis: the farthest vertex of
  // its mesh (body frame) from the axis, m (the sinkage's lowest point).
  double envelope_radius(const TriangleMesh& mesh) const;
  // Set speed (rad/s) t seconds after the run started.
  double set_speed(double t) const;
};

// A mesh body fixed to the chassis (hull, nose cone, a dropped box): its grain loads act on
// the craft, it has no joint.
struct AttachedSpec {
  std::string body;
  std::size_t mesh_body = 0;
  SolidMassProperties mass;  // body frame
};

struct BoxMass {
  double mass = 0;              // kg
  Vec3 size = Vec3::Zero();     // full edge lengths, m
  Vec3 offset = Vec3::Zero();   // centre relative to the chassis centre, chassis frame, m
  Vec3 inertia() const;         // principal moments m (b^2 + c^2) / 12, ..., kg m^2
};

struct CraftSpec {
  std::string mjcf_file;        // user MJCF/URDF (absolute); empty: generated from the fields below
  double total_mass = 0;        // kg; > 0: the chassis mass is what makes the craft this heavy
  BoxMass chassis;              // generated model: the free body that carries the motors
  Vec3 chassis_position = Vec3::Zero();  // world position of the chassis centre at the start, m
  std::optional<BoxMass> weight_box;
  std::vector<MotorSpec> motors;
  std::vector<AttachedSpec> attached;  // [[vehicle.parts]]
  Vec3 forward = Vec3::UnitX(); // travel direction in the chassis frame (speed, slip)
  bool fixed = false;           // chassis held in place (a test stand): no free joint
  bool container_guard = true;  // stop the run when a part reaches past a container wall
  // > 0: the run ends, complete, when a part comes within this distance (m) of the plane wall
  // ahead of the craft (in the direction it has travelled): the end of its bed. 0: off.
  double end_of_bed_margin = 0;
  int coupling_interval = 1;    // DEM steps per multibody step
  double servo_time_constant = 0.01;  // s, closed-loop time constant of the speed servos
  double max_motor_torque = 0;  // N m, 0: unlimited
  std::string chassis_body = "chassis";  // MJCF body whose motion is the craft's (user MJCF)
  SteadyOptions steady;         // steady window of the craft's speed and power (SPEC section 8)

  double craft_mass() const;    // chassis + weight box + parts, kg
};

// Reads [vehicle] ([vehicle.chassis], [vehicle.weight_box], [[vehicle.motors]], [[vehicle.parts]]) and marks the
// motors' mesh bodies as co-simulated in setup.model. Every key is checked; errors name file,
// line and key (a motor naming no [[bodies]] entry, a part that also has [bodies.motion], a
// craft mass below the parts' mass, an open mesh without an explicit mass, ...).
CraftSpec read_craft(const ConfigTable& vehicle, DemSetup& setup);

}  // namespace helica
