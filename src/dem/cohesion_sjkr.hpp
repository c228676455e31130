// Simplified JKR cohesion (LIGGGHTS `cohesion sjkr`): an attraction k A on every contact, with
// k the pair's cohesion energy density (J/m^3) and A the area of the circle where the two
// spheres (or the sphere and a plane) intersect, removed from the normal force.
#pragma once

#include <cmath>

namespace helica {

struct CohesionNoneModel {
  static constexpr bool kActive = false;
  template <class In>
  static double pull(const In&) {
    return 0.0;
  }
};

struct CohesionSjkrModel {
  static constexpr bool kActive = true;
  // Spheres of radii R_i, R_j at centre distance d = R_i + R_j - delta meet on a circle of
  // radius a, a^2 = delta (2 R_j - delta) (2 R_i - delta) (2 R_i + 2 R_j - delta) / (4 d^2);
  // against a plane (R_j = 0 here: a wall or mesh) a^2 = delta (2 R_i - delta). Zero overlap
  // gives zero area, so a pair that does not touch is not pulled.
  template <class In>
  [[gnu::always_inline]] static double contact_area(const In& c) {
    const double d = c.overlap, ri = c.radius_i, rj = c.radius_j;
    const double plane = d * (2.0 * ri - d);
    const double dist = ri + rj - d;
    const double lens = d * (2.0 * rj - d) * (2.0 * ri - d) * (2.0 * (ri + rj) - d) /
                        (4.0 * (rj > 0.0 ? dist * dist : 1.0));
    const double a2 = rj > 0.0 ? lens : plane;
    return 3.14159265358979323846 * (a2 > 0.0 ? a2 : 0.0);
  }
  template <class In>
  [[gnu::always_inline]] static double pull(const In& c) {
    return c.cohesion * contact_area(c);
  }
};

}  // namespace helica
