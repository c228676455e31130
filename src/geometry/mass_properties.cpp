#include "geometry/mass_properties.hpp"

#include <array>

#include <fmt/format.h>

#include "core/error.hpp"

namespace helica {

namespace {

// The sums f1 = w0 + w1 + w2, f2, f3 and g0..g2 of Eberly's formulation for one coordinate.
struct Subexpressions {
  double f1, f2, f3, g0, g1, g2;
};

Subexpressions subexpressions(double w0, double w1, double w2) {
  Subexpressions s;
  const double temp0 = w0 + w1;
  s.f1 = temp0 + w2;
  const double temp1 = w0 * w0;
  const double temp2 = temp1 + w1 * temp0;
  s.f2 = temp2 + w2 * s.f1;
  s.f3 = w0 * temp1 + w1 * temp2 + w2 * s.f2;
  s.g0 = s.f2 + w0 * (s.f1 + w0);
  s.g1 = s.f2 + w1 * (s.f1 + w1);
  s.g2 = s.f2 + w2 * (s.f1 + w2);
  return s;
}

}  // namespace

SolidMassProperties mesh_mass_properties(const TriangleMesh& mesh, double density) {
  if (!(density > 0)) throw Error(fmt::format("mesh mass properties: density must be > 0 (got {})", density));
  // Integrals of 1, x, y, z, x^2, y^2, z^2, xy, yz, zx over the enclosed volume, taken about
  // the bounding-box centre so that large offsets do not cost precision.
  Vec3 lo = Vec3::Constant(1e300), hi = Vec3::Constant(-1e300);
  for (const Vec3& v : mesh.vertices) {
    lo = lo.cwiseMin(v);
    hi = hi.cwiseMax(v);
  }
  const Vec3 origin = mesh.vertices.empty() ? Vec3::Zero() : Vec3(0.5 * (lo + hi));
  std::array<double, 10> in{};
  for (std::size_t t = 0; t < mesh.size(); ++t) {
    const Vec3 p0 = mesh.vertex(t, 0) - origin, p1 = mesh.vertex(t, 1) - origin, p2 = mesh.vertex(t, 2) - origin;
    const Vec3 d = (p1 - p0).cross(p2 - p0);
    const Subexpressions x = subexpressions(p0.x(), p1.x(), p2.x());
    const Subexpressions y = subexpressions(p0.y(), p1.y(), p2.y());
    const Subexpressions z = subexpressions(p0.z(), p1.z(), p2.z());
    in[0] += d.x() * x.f1;
    in[1] += d.x() * x.f2;
    in[2] += d.y() * y.f2;
    in[3] += d.z() * z.f2;
    in[4] += d.x() * x.f3;
    in[5] += d.y() * y.f3;
    in[6] += d.z() * z.f3;
    in[7] += d.x() * (p0.y() * x.g0 + p1.y() * x.g1 + p2.y() * x.g2);
    in[8] += d.y() * (p0.z() * y.g0 + p1.z() * y.g1 + p2.z() * y.g2);
    in[9] += d.z() * (p0.x() * z.g0 + p1.x() * z.g1 + p2.x() * z.g2);
  }
  in[0] /= 6.0;
  for (int i : {1, 2, 3}) in[i] /= 24.0;
  for (int i : {4, 5, 6}) in[i] /= 60.0;
  for (int i : {7, 8, 9}) in[i] /= 120.0;
  const double volume = in[0];
  if (!(volume > 0)) {
    throw Error(fmt::format("mesh mass properties: enclosed volume {:.4g} m^3 is not positive (the mesh must be "
                            "closed and wound outwards; give the mass and inertia explicitly otherwise)",
                            volume));
  }
  SolidMassProperties mp;
  mp.volume = volume;
  mp.mass = density * volume;
  const Vec3 c(in[1] / volume, in[2] / volume, in[3] / volume);  // about `origin`
  // Second moments about the centre of mass (parallel-axis shift), times density.
  const double xx = in[4] - volume * c.x() * c.x(), yy = in[5] - volume * c.y() * c.y(),
               zz = in[6] - volume * c.z() * c.z();
  const double xy = in[7] - volume * c.x() * c.y(), yz = in[8] - volume * c.y() * c.z(),
               zx = in[9] - volume * c.z() * c.x();
  mp.inertia << yy + zz, -xy, -zx,  //
      -xy, xx + zz, -yz,            //
      -zx, -yz, xx + yy;
  mp.inertia *= density;
  mp.centre = c + origin;
  return mp;
}

}  // namespace helica
