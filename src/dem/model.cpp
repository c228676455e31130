#include "dem/model.hpp"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>

#include "core/error.hpp"

namespace helica {

int DemModel::material_index(const std::string& name) const {
  for (std::size_t i = 0; i < materials.size(); ++i) {
    if (materials[i].name == name) return static_cast<int>(i);
  }
  throw Error(fmt::format("material '{}' is not part of this simulation", name));
}

MeshBodySpec make_mesh_body(std::string name, const TriangleMesh& mesh, int material, const Pose& initial_pose,
                            const PrescribedMotion& motion, const SliceSpec& slices, double motion_start) {
  MeshBodySpec b;
  b.name = std::move(name);
  b.collider = std::make_shared<const MeshCollider>(mesh);
  b.mesh = std::make_shared<const TriangleMesh>(mesh);
  b.material = material;
  b.initial_pose = initial_pose;
  b.motion = motion;
  b.motion_start = motion_start;
  b.slices = slices;
  Vec3 lo = mesh.vertices.front(), hi = lo;
  for (const Vec3& v : mesh.vertices) {
    lo = lo.cwiseMin(v);
    hi = hi.cwiseMax(v);
  }
  b.bound_centre = 0.5 * (lo + hi);
  for (const Vec3& v : mesh.vertices) {
    const Vec3 u = v - b.bound_centre;
    b.bound_radius = std::max(b.bound_radius, u.norm());
    for (int k = 0; k < 3; ++k) {
      b.bound_half_length[k] = std::max(b.bound_half_length[k], std::abs(u[k]));
      b.bound_axis_radius[k] = std::max(b.bound_axis_radius[k], std::hypot(u[(k + 1) % 3], u[(k + 2) % 3]));
    }
  }
  return b;
}

double mesh_point_travel(const MeshBodySpec& b, const Pose& then, const Pose& now, double reach) {
  // A body point p moves by shift + (R - I) w, w = then.orientation (p - c), R the rotation
  // from then to now; |(R - I) w| = 2 sin(theta/2) |w x axis| = 2 |w x h|, h = R's quaternion
  // vector part (either sign). With w = s e + q (e a body axis in the world, q normal to it),
  // |w x h| <= |s| |e x h| + |q| |h|.
  const Vec3 shift = now.to_world(b.bound_centre) - then.to_world(b.bound_centre);
  const Vec3 h = (now.orientation * then.orientation.conjugate()).vec();
  const double sin_half = h.norm();
  double spin = sin_half * (b.bound_radius + reach);
  for (int k = 0; k < 3; ++k) {
    const Vec3 e = then.orientation * Vec3::Unit(k);
    spin = std::min(spin, e.cross(h).norm() * (b.bound_half_length[k] + reach) +
                              sin_half * (b.bound_axis_radius[k] + reach));
  }
  return shift.norm() + 2.0 * spin;
}

double mesh_spin_radius(const MeshBodySpec& b, const Pose& pose, double reach) {
  // Distance from the spin axis of a point p = c + w: at most the centre's (d_axis) plus w's
  // distance from the parallel axis through c, |w x a| <= |s| |e x a| + |q| as above.
  const Vec3 a = b.motion.axis_world.normalized();
  const Vec3 arm = pose.to_world(b.bound_centre) - b.motion.axis_point;
  const double d_axis = (arm - arm.dot(a) * a).norm();
  double rho = b.bound_radius + reach;
  for (int k = 0; k < 3; ++k) {
    const Vec3 e = pose.orientation * Vec3::Unit(k);
    rho = std::min(rho, e.cross(a).norm() * (b.bound_half_length[k] + reach) + b.bound_axis_radius[k] + reach);
  }
  return d_axis + rho;
}

void DemModel::build_pair_table(const MaterialLibrary& lib) {
  const std::size_t n = materials.size();
  pair_table.assign(n * n, PairParams{});
  for (std::size_t a = 0; a < n; ++a) {
    for (std::size_t b = 0; b < n; ++b) {
      // Pairs that can never touch (two wall materials) need no interaction.
      if (!lib.has_interaction(materials[a].name, materials[b].name)) continue;
      pair_table[a * n + b] = make_pair_params(materials[a], materials[b],
                                               lib.interaction(materials[a].name, materials[b].name));
    }
  }
}

}  // namespace helica
