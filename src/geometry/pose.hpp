// Placement of a body in the world frame (z up, gravity -z) from a [pose] table: the body's
// spin axis is turned onto the requested world axis, then rolled about it by roll_deg.
#pragma once

#include <cmath>
#include <string>

#include <fmt/format.h>

#include "core/types.hpp"
#include "core/units.hpp"
#include "io/config.hpp"

namespace helica {

// x_world = orientation * x_body + position. `position` is where the body-frame origin sits.
struct Pose {
  Vec3 position = Vec3::Zero();
  Quat orientation = Quat::Identity();

  Vec3 to_world(const Vec3& body_point) const { return orientation * body_point + position; }
  Vec3 rotate(const Vec3& body_vector) const { return orientation * body_vector; }
};

// The rotation that takes unit vector `from` onto unit vector `to` by the shortest arc. When
// the two are opposite the arc is not unique; we turn half a turn about a fixed perpendicular
// (`from` crossed with the coordinate axis it is least aligned with), so the choice is
// deterministic and documented (docs/rft.md).
inline Quat rotation_between(const Vec3& from, const Vec3& to) {
  const Vec3 a = from.normalized(), b = to.normalized();
  const double c = a.dot(b);
  if (c < -1.0 + 1e-12) {
    int smallest = 0;
    for (int i = 1; i < 3; ++i) {
      if (std::abs(a[i]) < std::abs(a[smallest])) smallest = i;
    }
    const Vec3 perp = a.cross(Vec3::Unit(smallest)).normalized();
    return Quat(Eigen::AngleAxisd(kPi, perp));
  }
  return Quat::FromTwoVectors(a, b);
}

// Pose from its parts: the body spin axis goes onto `world_axis`, then a right-handed roll of
// roll_rad about world_axis (so the blade or grouser phase can be chosen).
inline Pose make_pose(const Vec3& position, const Vec3& body_spin_axis, const Vec3& world_axis,
                      double roll_rad) {
  Pose p;
  p.position = position;
  const Vec3 axis = world_axis.normalized();
  p.orientation = Quat(Eigen::AngleAxisd(roll_rad, axis)) * rotation_between(body_spin_axis, axis);
  p.orientation.normalize();
  return p;
}

// Reads [pose]: position = [x, y, z] (m, default origin), axis = [x, y, z] (world direction of
// the body spin axis, default: the body axis itself, i.e. no turn), roll_deg (default 0).
// Calls finish(), so unknown keys are rejected.
inline Pose read_pose(const ConfigTable& pose_table, const Vec3& body_spin_axis) {
  const Vec3 position = pose_table.get_vec3("position", Vec3::Zero());
  Vec3 axis = pose_table.get_vec3("axis", body_spin_axis);
  if (!(axis.norm() > 1e-12)) pose_table.fail("axis", "must be a non-zero direction");
  const double roll_deg = pose_table.get_double("roll_deg", 0.0);
  if (std::abs(roll_deg) > 1e6) {
    pose_table.fail("roll_deg", fmt::format("must be an angle in degrees, got {}", roll_deg));
  }
  pose_table.finish();
  if (!(body_spin_axis.norm() > 1e-12)) {
    pose_table.fail("", "the body has no spin axis to orient");
  }
  return make_pose(position, body_spin_axis, axis, deg_to_rad(roll_deg));
}

}  // namespace helica
