// The contact law, defined once: Hertz-Mindlin (no slip) with a rolling model and a cohesion
// model chosen per run, written branch-free on scalars so that the batched force pass
// vectorises it and the scalar paths (reference kernel, walls, meshes) evaluate the same bits.
#pragma once

#include <cmath>

#include "dem/contact_models.hpp"

namespace helica {

// One contact as the law sees it. The normal points from body i to body j; relative
// velocities are i minus j at the contact point.
struct ContactLawIn {
  double overlap;            // delta_n >= 0, m (0 for a pair that does not touch)
  double nx, ny, nz;         // unit normal, from i to j
  double vrx, vry, vrz;      // velocity of i minus that of j at the contact point, m/s
  double wrx, wry, wrz;      // angular velocity of i minus that of j, rad/s
  double r_eff, m_eff;       // R*, m*
  double radius_i, radius_j; // the two spheres' radii; radius_j = 0: a wall or mesh (a plane)
  double lever_i, lever_j;   // contact point to the centres of mass (rolling arms); lever_j = 0 for walls
  double inv_ii, inv_ij;     // 1 / smallest principal moment of i and j (0 for walls)
  double dt;
  double e_star, g_star, damping, friction, rolling, cohesion;  // PairParams of the materials
  double hx, hy, hz;         // tangential history delta_t, m
};

struct ContactLawOut {
  double fx, fy, fz;  // force on i; j receives the opposite
  double rx, ry, rz;  // rolling torque per unit lever on i (torque_i = lever_i r, torque_j = -lever_j r)
  double hx, hy, hz;  // the history after this step
};

// SPEC section 2: normal force (4/3) E* sqrt(R*) delta^3/2 plus the damping
// 2 sqrt(5/6) beta sqrt(S_n m*) v_n, less the cohesion model's pull; tangential spring
// 8 G* a on the history rotated into the contact plane (its length kept) and advanced by
// v_t dt, with its damping, truncated on sliding so that the spring alone gives mu |F_n|; then
// the rolling model's torque. Every path is computed and selected, so the batch loop has no
// branch; a division a lane does not use gets a safe denominator.
template <class Rolling, class Cohesion>
[[gnu::always_inline]] inline void contact_law(const ContactLawIn& c, ContactLawOut& o) {
  const double nx = c.nx, ny = c.ny, nz = c.nz;
  const double e_star = c.e_star;
  const double contact_radius = std::sqrt(c.r_eff * c.overlap);
  const double s_n = 2.0 * e_star * contact_radius;
  const double s_t = 8.0 * c.g_star * contact_radius;
  const double v_n = c.vrx * nx + c.vry * ny + c.vrz * nz;
  const double f_elastic = (4.0 / 3.0) * e_star * contact_radius * c.overlap;
  const double gamma_n = c.damping * std::sqrt(s_n * c.m_eff);
  double f_n = f_elastic + gamma_n * v_n;  // along -n on i (repulsive positive)
  if constexpr (Cohesion::kActive) f_n -= Cohesion::pull(c);
  const double vtx = c.vrx - v_n * nx, vty = c.vry - v_n * ny, vtz = c.vrz - v_n * nz;
  // History rotated into the contact plane keeping its length, then advanced.
  double hx = c.hx, hy = c.hy, hz = c.hz;
  const double old2 = hx * hx + hy * hy + hz * hz;
  const double hn = hx * nx + hy * ny + hz * nz;
  hx -= hn * nx;
  hy -= hn * ny;
  hz -= hn * nz;
  const double new2 = hx * hx + hy * hy + hz * hz;
  const double keep = new2 > 0.0 ? std::sqrt(old2 / (new2 > 0.0 ? new2 : 1.0)) : 1.0;
  hx = hx * keep + vtx * c.dt;
  hy = hy * keep + vty * c.dt;
  hz = hz * keep + vtz * c.dt;
  const double gamma_t = c.damping * std::sqrt(s_t * c.m_eff);
  double ftx = -s_t * hx - gamma_t * vtx, fty = -s_t * hy - gamma_t * vty, ftz = -s_t * hz - gamma_t * vtz;
  const double limit = c.friction * std::abs(f_n);
  const double ft2 = ftx * ftx + fty * fty + ftz * ftz;
  const bool slide = ft2 > limit * limit;
  const double cut = slide ? limit / std::sqrt(slide ? ft2 : 1.0) : 1.0;
  ftx *= cut;
  fty *= cut;
  ftz *= cut;
  const double inv_st = 1.0 / s_t;
  o.hx = slide ? -ftx * inv_st : hx;
  o.hy = slide ? -fty * inv_st : hy;
  o.hz = slide ? -ftz * inv_st : hz;
  o.fx = -f_n * nx + ftx;
  o.fy = -f_n * ny + fty;
  o.fz = -f_n * nz + ftz;
  Rolling::torque(c, f_n, o);
}

}  // namespace helica
