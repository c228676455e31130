// Per-body load accounting for DEM geometry: sums contact forces and torques on one body, in
// world and body frames, about any point, with rolling friction, drive power and axial slices.
#pragma once

#include <cstddef>
#include <vector>

#include "core/types.hpp"
#include "geometry/pose.hpp"

namespace helica {

// One contact's load on the body (not on the grain), world frame.
struct ContactLoad {
  Vec3 point_world = Vec3::Zero();           // where the force acts (the contact point), m
  Vec3 force_world = Vec3::Zero();           // N, on the body
  Vec3 rolling_torque_world = Vec3::Zero();  // N m, rolling-friction torque on the body
};

// Axial slices of a body: `count` equal slices of the body-frame coordinate
// s = axis_body . x_body between axial_min and axial_max (slice i holds
// [axial_min + i w, axial_min + (i + 1) w), w = (axial_max - axial_min) / count; the last one
// also holds axial_max). Loads whose s lies outside go to a separate "outside" sum, so that
// slices + outside = total. count = 0: no slicing.
struct SliceSpec {
  std::size_t count = 0;
  Vec3 axis_body = Vec3::UnitZ();
  double axial_min = 0;
  double axial_max = 0;
};

class BodyLoadAccumulator {
 public:
  BodyLoadAccumulator() = default;
  // Throws helica::Error when count > 0 and the range is empty or not finite, or the axis is zero.
  explicit BodyLoadAccumulator(const SliceSpec& slices);

  // Zeroes the sums; `body_pose` is the body's pose for the loads that follow (for the body
  // frame and the slices). Moments are accumulated about body_pose.position.
  void reset(const Pose& body_pose);
  void add(const ContactLoad& load);
  // Adds another accumulator's sums (e.g. one per thread, merged in a fixed order for
  // determinism). Both must have been reset with the same pose and built with the same slices.
  void merge(const BodyLoadAccumulator& other);
  // The sums as plain numbers (count, force, moment, rolling, outside, slices), for sending
  // between ranks; add_sums adds such a record (from an accumulator with the same slices).
  void append_sums(std::vector<double>& out) const;
  // Reads one record from `in` at `at` and moves `at` past it.
  void add_sums(const std::vector<double>& in, std::size_t& at);

  std::size_t contact_count() const { return count_; }
  const Pose& pose() const { return pose_; }

  // World frame. torque_world includes the rolling-friction torques; rolling_torque_world is
  // that part alone (the same about every point, and mesh-resolution sensitive).
  Vec3 force_world() const { return force_; }
  Vec3 torque_world(const Vec3& about_world) const;
  Vec3 rolling_torque_world() const { return rolling_; }
  // Body frame: the world vectors rotated by the inverse of the body orientation; the moment
  // point is still given in the world frame.
  Vec3 force_body() const;
  Vec3 torque_body(const Vec3& about_world) const;
  Vec3 rolling_torque_body() const;

  // Torque of the contacts about the axis through axis_point along axis (unit or not): the
  // component along axis of the torque about axis_point.
  double axis_torque(const Vec3& axis_point_world, const Vec3& axis_world) const;
  // Mechanical power the motor delivers to hold the spin omega (rad/s, signed about axis)
  // against the grains: P = -omega * axis_torque. Positive when the grains resist the spin.
  double drive_power(const Vec3& axis_point_world, const Vec3& axis_world, double omega) const;
  // The part of drive_power due to rolling friction alone.
  double rolling_drive_power(const Vec3& axis_world, double omega) const;

  const SliceSpec& slices() const { return spec_; }
  const std::vector<Vec3>& slice_forces_world() const { return slice_force_; }
  std::vector<Vec3> slice_forces_body() const;
  Vec3 outside_slices_force_world() const { return outside_force_; }
  // Slice index of a body-frame point, or -1 when outside [axial_min, axial_max] (or no slices).
  long slice_of(const Vec3& body_point) const;

 private:
  SliceSpec spec_;
  Pose pose_;
  std::size_t count_ = 0;
  Vec3 force_ = Vec3::Zero();
  Vec3 moment_ = Vec3::Zero();  // of the forces about pose_.position
  Vec3 rolling_ = Vec3::Zero();
  std::vector<Vec3> slice_force_;
  Vec3 outside_force_ = Vec3::Zero();
};

}  // namespace helica
