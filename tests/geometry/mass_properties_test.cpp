// Mesh mass properties against closed forms: boxes (exact), a rotated and shifted box (tensor
// transforms), a faceted cylinder (inscribed polygon prism formulas), and bad meshes refused.
#include <gtest/gtest.h>

#include <cmath>

#include "core/error.hpp"
#include "geometry/mass_properties.hpp"
#include "geometry/primitives.hpp"

namespace helica {
namespace {

TriangleMesh box(const Vec3& size, int n = 2) {
  return make_lattice_solid(n, n, n, [&](int i, int j, int k) {
    return Vec3((i / double(n) - 0.5) * size.x(), (j / double(n) - 0.5) * size.y(), (k / double(n) - 0.5) * size.z());
  });
}

TEST(SolidMassProperties, BoxMatchesClosedForm) {
  const Vec3 s(0.1, 0.04, 0.02);
  const double rho = 1070;
  const SolidMassProperties mp = mesh_mass_properties(box(s, 3), rho);
  const double m = rho * s.prod();
  EXPECT_NEAR(mp.volume, s.prod(), 1e-15);
  EXPECT_NEAR(mp.mass, m, 1e-12);
  EXPECT_LT(mp.centre.norm(), 1e-15);
  EXPECT_NEAR(mp.inertia(0, 0), m / 12 * (s.y() * s.y() + s.z() * s.z()), 1e-14);
  EXPECT_NEAR(mp.inertia(1, 1), m / 12 * (s.x() * s.x() + s.z() * s.z()), 1e-14);
  EXPECT_NEAR(mp.inertia(2, 2), m / 12 * (s.x() * s.x() + s.y() * s.y()), 1e-14);
  EXPECT_NEAR(mp.inertia(0, 1), 0, 1e-16);
  EXPECT_NEAR(mp.inertia(1, 2), 0, 1e-16);
}

TEST(SolidMassProperties, RotatedShiftedBoxTransformsAsATensor) {
  const Vec3 s(0.1, 0.04, 0.02);
  TriangleMesh mesh = box(s);
  const SolidMassProperties ref = mesh_mass_properties(mesh, 1000);
  const Mat3 r = Eigen::AngleAxisd(0.7, Vec3(1, 2, 3).normalized()).toRotationMatrix();
  const Vec3 shift(2.0, -1.0, 0.5);  // far from the origin: precision must hold
  mesh.transform(r, shift);
  const SolidMassProperties mp = mesh_mass_properties(mesh, 1000);
  EXPECT_NEAR(mp.mass, ref.mass, 1e-12);
  EXPECT_LT((mp.centre - shift).norm(), 1e-12);
  EXPECT_LT((mp.inertia - r * ref.inertia * r.transpose()).norm(), 1e-12 * ref.inertia.norm() + 1e-15);
}

TEST(SolidMassProperties, FacetedCylinderMatchesPrismFormulas) {
  const double radius = 0.025, length = 0.1;
  const int n = 64;
  const TriangleMesh mesh = make_revolved_solid({{0, 0}, {radius, 0}, {radius, length}, {0, length}}, n);
  const SolidMassProperties mp = mesh_mass_properties(mesh, 1.0);
  // Regular n-gon of circumradius R: area A = n R^2 sin(2 pi / n) / 2, polar second moment
  // per area J/A = R^2 (2 + cos(2 pi / n)) / 6.
  const double a = 0.5 * n * radius * radius * std::sin(2 * kPi / n);
  const double j_per_area = radius * radius * (2 + std::cos(2 * kPi / n)) / 6;
  const double m = a * length;
  EXPECT_NEAR(mp.mass, m, 1e-12 * m);
  EXPECT_NEAR(mp.centre.z(), 0.5 * length, 1e-14);
  EXPECT_NEAR(mp.inertia(2, 2), m * j_per_area, 1e-9 * m * j_per_area);
  EXPECT_NEAR(mp.inertia(0, 0), m * (0.5 * j_per_area + length * length / 12), 1e-9 * mp.inertia(0, 0));
}

TEST(SolidMassProperties, OpenOrInvertedMeshIsRefused) {
  TriangleMesh mesh = box(Vec3(1, 1, 1));
  for (auto& t : mesh.triangles) std::swap(t[1], t[2]);  // inward winding
  EXPECT_THROW(mesh_mass_properties(mesh, 1000), Error);
  EXPECT_THROW(mesh_mass_properties(box(Vec3(1, 1, 1)), 0.0), Error);
}

}  // namespace
}  // namespace helica
