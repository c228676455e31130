// Contacts as the engine prepares them: the material pair's parameters, one contact's
// kinematics, its history and its result, evaluated by the one contact law (contact_law.hpp).
#pragma once

#include <cmath>
#include <string>
#include <vector>

#include "core/types.hpp"
#include "dem/contact_law.hpp"
#include "dem/contact_models.hpp"
#include "materials/material.hpp"

namespace helica {

// Per material pair, precomputed once from the two materials and their interaction.
struct PairParams {
  double e_star = 0;          // effective Young's modulus E*, Pa
  double g_star = 0;          // effective shear modulus G*, Pa
  double damping_factor = 0;  // -2 sqrt(5/6) beta, >= 0 (beta = ln e / sqrt(ln^2 e + pi^2))
  double friction = 0;        // sliding friction mu_s
  double rolling_friction = 0;  // mu_r
  double cohesion_energy_density = 0;  // k of the SJKR cohesion, J/m^3 (cohesion_sjkr.hpp)
};

PairParams make_pair_params(const Material& a, const Material& b, const Interaction& i);

// Geometry and relative motion of one contact, prepared by the engine. The normal points
// from body i to body j; relative velocities are i minus j at the contact point.
struct ContactKinematics {
  double overlap;       // delta_n > 0, m
  Vec3 normal;          // unit, from i to j
  Vec3 v_rel;           // velocity of i minus velocity of j at the contact point
  Vec3 w_rel;           // angular velocity of i minus that of j
  double r_eff;         // R*
  double m_eff;         // m*
  double lever_i;       // distance contact point -> centre of i (rolling friction arm)
  double lever_j;       // same for j (0 for walls)
  double inv_inertia_i; // 1 / I_i (smallest principal moment), for the rolling-torque limit
  double inv_inertia_j; // 0 for walls
  double dt;
  double radius_i = 0;  // sphere radii, for the contact area of cohesion models
  double radius_j = 0;  // 0 for walls and meshes (a plane)
};

struct ContactResult {
  Vec3 force_on_i;   // force on i; j receives the opposite
  Vec3 rolling_on_i; // rolling torque per unit lever on i: torque_i = lever_i * rolling_on_i,
                     // torque_j = -lever_j * rolling_on_i
};

// Per-contact history that persists while the contact lasts.
struct ContactHistory {
  Vec3 tangential = Vec3::Zero();  // accumulated tangential displacement delta_t, m
};

// The contact law (contact_law.hpp) on one contact of the scalar paths (reference kernel,
// walls, meshes), with the models' types; the history is advanced in place.
template <class Rolling, class Cohesion>
[[gnu::always_inline]] inline ContactResult contact_forces(const PairParams& p, const ContactKinematics& k,
                                                           ContactHistory& h) {
  const ContactLawIn in{k.overlap,          k.normal.x(),      k.normal.y(),      k.normal.z(),  k.v_rel.x(),
                        k.v_rel.y(),        k.v_rel.z(),       k.w_rel.x(),       k.w_rel.y(),   k.w_rel.z(),
                        k.r_eff,            k.m_eff,           k.radius_i,        k.radius_j,    k.lever_i,
                        k.lever_j,          k.inv_inertia_i,   k.inv_inertia_j,   k.dt,          p.e_star,
                        p.g_star,           p.damping_factor,  p.friction,        p.rolling_friction,
                        p.cohesion_energy_density,              h.tangential.x(), h.tangential.y(),
                        h.tangential.z()};
  ContactLawOut out;
  contact_law<Rolling, Cohesion>(in, out);
  h.tangential = Vec3(out.hx, out.hy, out.hz);
  return {Vec3(out.fx, out.fy, out.fz), Vec3(out.rx, out.ry, out.rz)};
}

// The same with the models chosen at run time (a branch on run constants, not on the contact).
inline ContactResult contact_forces(RollingModel rolling, CohesionModel cohesion, const PairParams& p,
                                    const ContactKinematics& k, ContactHistory& h) {
  return with_contact_model(rolling, cohesion, [&]<class Rolling, class Cohesion>() {
    return contact_forces<Rolling, Cohesion>(p, k, h);
  });
}

// Rayleigh time step of a grain of radius r: pi r sqrt(rho / G) / (0.1631 nu + 0.8766).
double rayleigh_time(double radius, const Material& m);
// Hertz contact duration of a head-on impact at speed v: 2.87 (m*^2 / (R* E*^2 v))^(1/5).
double hertz_contact_time(double m_eff, double r_eff, double e_star, double v);

}  // namespace helica
