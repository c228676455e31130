// The contact-law interface: a law is a small pure function from contact kinematics and its
// history to a force and a rolling torque. Laws are chosen once per run, never per contact.
#pragma once

#include <cmath>
#include <string>
#include <vector>

#include "core/types.hpp"
#include "materials/material.hpp"

namespace helica {

// Per material pair, precomputed once from the two materials and their interaction.
struct PairParams {
  double e_star = 0;          // effective Young's modulus E*, Pa
  double g_star = 0;          // effective shear modulus G*, Pa
  double damping_factor = 0;  // -2 sqrt(5/6) beta, >= 0 (beta = ln e / sqrt(ln^2 e + pi^2))
  double friction = 0;        // sliding friction mu_s
  double rolling_friction = 0;  // mu_r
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

enum class RollingModel { none, constant_torque };

// Hertz-Mindlin (no slip) of SPEC section 2 with the constant directional torque rolling model.
// The tangential history is first rotated into the current contact plane (keeping its length),
// then advanced by v_t dt; on sliding it is truncated so the spring alone gives mu |F_n|.
template <RollingModel Rolling>
[[gnu::always_inline]] inline ContactResult hertz_mindlin(const PairParams& p, const ContactKinematics& k, ContactHistory& h) {
  const Vec3& n = k.normal;
  const double contact_radius = std::sqrt(k.r_eff * k.overlap);  // a = sqrt(R* delta)
  const double s_n = 2.0 * p.e_star * contact_radius;
  const double s_t = 8.0 * p.g_star * contact_radius;
  const double v_n = k.v_rel.dot(n);  // > 0 approaching
  const double f_elastic = (4.0 / 3.0) * p.e_star * contact_radius * k.overlap;
  const double gamma_n = p.damping_factor * std::sqrt(s_n * k.m_eff);
  const double f_n = f_elastic + gamma_n * v_n;  // magnitude along -n on i (may turn negative)

  const Vec3 v_t = k.v_rel - v_n * n;
  Vec3 dt_hist = h.tangential;
  const double old_len2 = dt_hist.squaredNorm();
  if (old_len2 > 0.0) {
    dt_hist -= dt_hist.dot(n) * n;
    const double new_len2 = dt_hist.squaredNorm();
    if (new_len2 > 0.0) dt_hist *= std::sqrt(old_len2 / new_len2);
  }
  dt_hist += v_t * k.dt;
  const double gamma_t = p.damping_factor * std::sqrt(s_t * k.m_eff);
  Vec3 f_t = -s_t * dt_hist - gamma_t * v_t;
  const double limit = p.friction * std::abs(f_n);
  const double ft2 = f_t.squaredNorm();
  if (ft2 > limit * limit) {
    f_t *= limit / std::sqrt(ft2);
    dt_hist = -f_t / s_t;
  }
  h.tangential = dt_hist;

  ContactResult r;
  r.force_on_i = -f_n * n + f_t;
  r.rolling_on_i = Vec3::Zero();
  if constexpr (Rolling == RollingModel::constant_torque) {
    const double w = k.w_rel.norm();
    if (w > 0.0 && p.rolling_friction > 0.0) {
      double mag = p.rolling_friction * std::abs(f_n);
      // A constant torque would reverse a nearly stopped relative spin every step (chatter);
      // cap it at what stops the relative spin within this step.
      const double stop = w / (k.dt * (k.lever_i * k.inv_inertia_i + k.lever_j * k.inv_inertia_j));
      if (mag > stop) mag = stop;
      r.rolling_on_i = (-mag / w) * k.w_rel;
    }
  }
  return r;
}

// Rayleigh time step of a grain of radius r: pi r sqrt(rho / G) / (0.1631 nu + 0.8766).
double rayleigh_time(double radius, const Material& m);
// Hertz contact duration of a head-on impact at speed v: 2.87 (m*^2 / (R* E*^2 v))^(1/5).
double hertz_contact_time(double m_eff, double r_eff, double e_star, double v);

}  // namespace helica
