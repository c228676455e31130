// The bounds behind the mesh-only rebuild trigger: how far a body point near a mesh can move
// between two poses (co-simulated bodies) and how far from the spin axis it can lie (prescribed
// spin). Checked against sampled points at the edge of the reach, and for tightness on a screw.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "dem/model.hpp"
#include "geometry/screw.hpp"

namespace helica {
namespace {

constexpr double kReach = 0.004;  // grain radius + skin, m

MeshBodySpec screw_body(const Pose& pose, const PrescribedMotion& motion = {}) {
  ScrewParams p;
  p.pitch = 0.06;
  p.outer_radius = 0.025;
  p.inner_radius = 0.005;
  p.length = 0.10;
  p.segments_per_turn = 24;
  p.radial_segments = 2;
  return make_mesh_body("screw", make_screw_mesh(p), 0, pose, motion);
}

Quat random_rotation(std::mt19937_64& rng) {
  std::normal_distribution<double> g;
  return Quat(g(rng), g(rng), g(rng), g(rng)).normalized();
}

// Body-frame points at the reach's edge around the mesh's vertices (the extreme points of the
// grown mesh lie on such spheres).
std::vector<Vec3> points_near_mesh(const MeshBodySpec& b, std::mt19937_64& rng, std::size_t n) {
  std::normal_distribution<double> g;
  std::uniform_int_distribution<std::size_t> pick(0, b.mesh->vertices.size() - 1);
  std::vector<Vec3> out;
  for (std::size_t k = 0; k < n; ++k) {
    out.push_back(b.mesh->vertices[pick(rng)] + kReach * Vec3(g(rng), g(rng), g(rng)).normalized());
  }
  return out;
}

TEST(MeshTravel, BoundingCylindersHoldTheMesh) {
  const MeshBodySpec b = screw_body(Pose{});
  // The screw lies along body z: half its length and its blade radius, against the sphere.
  EXPECT_NEAR(b.bound_half_length.z(), 0.05, 1e-3);
  EXPECT_NEAR(b.bound_axis_radius.z(), 0.025, 1e-3);
  EXPECT_GT(b.bound_radius, 0.055);
  for (const Vec3& v : b.mesh->vertices) {
    const Vec3 u = v - b.bound_centre;
    for (int k = 0; k < 3; ++k) {
      EXPECT_LE(std::abs(u[k]), b.bound_half_length[k] + 1e-15);
      EXPECT_LE(std::hypot(u[(k + 1) % 3], u[(k + 2) % 3]), b.bound_axis_radius[k] + 1e-15);
    }
  }
}

TEST(MeshTravel, PointTravelBoundsEveryPointNearTheMesh) {
  std::mt19937_64 rng(11);
  std::normal_distribution<double> g;
  const MeshBodySpec b = screw_body(Pose{});
  const std::vector<Vec3> points = points_near_mesh(b, rng, 400);
  double worst = 0;  // largest sampled travel over its bound
  for (int trial = 0; trial < 300; ++trial) {
    const Pose then{Vec3(g(rng), g(rng), g(rng)) * 0.1, random_rotation(rng)};
    // Small turns about the screw's own axis (a driven screw), small arbitrary turns, and large
    // arbitrary ones; with shifts.
    const double angle = trial < 100 ? 0.02 * g(rng) : (trial < 200 ? 0.05 : 2.0) * std::abs(g(rng));
    const Vec3 axis = trial < 100 ? then.rotate(Vec3::UnitZ()) + 0.05 * Vec3(g(rng), g(rng), g(rng))
                                  : Vec3(g(rng), g(rng), g(rng));
    const Pose now{then.position + 0.002 * Vec3(g(rng), g(rng), g(rng)),
                   (Quat(Eigen::AngleAxisd(angle, axis.normalized())) * then.orientation).normalized()};
    const double bound = mesh_point_travel(b, then, now, kReach);
    for (const Vec3& p : points) worst = std::max(worst, (now.to_world(p) - then.to_world(p)).norm() / bound);
  }
  EXPECT_LE(worst, 1.0 + 1e-12);
  EXPECT_GT(worst, 0.5);  // the sampled points come near the bound: it is not loose by far
}

TEST(MeshTravel, SpinAboutTheScrewAxisIsBoundedByItsRadiusNotItsSphere) {
  const MeshBodySpec b = screw_body(Pose{});
  const Pose then{};
  const Pose now{Vec3::Zero(), Quat(Eigen::AngleAxisd(0.01, Vec3::UnitZ()))};
  const double sphere = 2.0 * std::sin(0.005) * (b.bound_radius + kReach);
  const double cylinder = 2.0 * std::sin(0.005) * (b.bound_axis_radius.z() + kReach);
  EXPECT_NEAR(mesh_point_travel(b, then, now, kReach), cylinder, 1e-12);
  EXPECT_LT(mesh_point_travel(b, then, now, kReach), 0.55 * sphere);
}

TEST(MeshTravel, SpinRadiusBoundsEveryPointNearTheMeshAlongTheMotion) {
  std::mt19937_64 rng(5);
  std::normal_distribution<double> g;
  for (int trial = 0; trial < 20; ++trial) {
    PrescribedMotion motion;
    motion.rpm = 60;
    motion.axis_world = (trial < 10 ? Vec3::UnitZ() + 0.1 * Vec3(g(rng), g(rng), g(rng)) : Vec3(g(rng), g(rng), g(rng)))
                            .normalized();
    motion.axis_point = 0.02 * Vec3(g(rng), g(rng), g(rng));
    motion.velocity = 0.01 * Vec3(g(rng), g(rng), g(rng));
    const Pose initial{0.01 * Vec3(g(rng), g(rng), g(rng)), trial < 10 ? Quat::Identity() : random_rotation(rng)};
    const MeshBodySpec b = screw_body(initial, motion);
    const double rho = mesh_spin_radius(b, initial, kReach);
    const std::vector<Vec3> points = points_near_mesh(b, rng, 200);
    double worst = 0;
    for (double t : {0.0, 0.13, 0.41, 0.77}) {
      const Pose pose = evaluate_motion(motion, initial, t).pose();
      const Vec3 c = axis_point_at(motion, t);
      const Vec3 a = motion.axis_world;
      for (const Vec3& p : points) {
        const Vec3 arm = pose.to_world(p) - c;
        worst = std::max(worst, (arm - arm.dot(a) * a).norm() / rho);
      }
    }
    EXPECT_LE(worst, 1.0 + 1e-12) << "trial " << trial;
    EXPECT_GT(worst, 0.5) << "trial " << trial;
  }
}

}  // namespace
}  // namespace helica
