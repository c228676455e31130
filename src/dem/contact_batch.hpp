// The contact law (contact_law.hpp) for a batch of grain-grain and grain-wall contacts held
// as structure of arrays, branch-free so that the compiler vectorises it.
#pragma once

#include <cstddef>
#include <cstdint>

namespace helica {

inline constexpr std::size_t kContactBatch = 64;

// One batch of neighbour pairs: the engine fills the inputs, hertz_mindlin_batch() the outputs.
// Pairs that do not touch (|d| >= R_i + R_j) come out with zero loads and a zero history, so
// the caller need not branch on contact.
// Lever arms follow from the normal: l_i = o_i + (R_i - delta/2) n and l_j = o_j - (R_j - delta/2) n,
// with o the sphere centre minus its body's centre of mass (zero for one-sphere grains).
// A static wall is a contact with r_j = m_j = 0 (and w_j, o_j, 1/I_j zero): R* = R_i, m* = m_i,
// d from the centre to the wall with |d| the centre's distance to it.
struct ContactBatch {
  std::size_t size = 0;
  // Inputs.
  alignas(64) double dx[kContactBatch], dy[kContactBatch], dz[kContactBatch];  // x_j - x_i, m
  alignas(64) double dist2[kContactBatch];                                     // |d|^2
  alignas(64) double ri[kContactBatch], rj[kContactBatch];                     // sphere radii
  alignas(64) double mi[kContactBatch], mj[kContactBatch];                     // body masses
  alignas(64) double inv_ii[kContactBatch], inv_ij[kContactBatch];  // 1 / smallest principal moment
  alignas(64) double vx[kContactBatch], vy[kContactBatch], vz[kContactBatch];  // v_i - v_j (COM)
  alignas(64) double wix[kContactBatch], wiy[kContactBatch], wiz[kContactBatch];
  alignas(64) double wjx[kContactBatch], wjy[kContactBatch], wjz[kContactBatch];
  alignas(64) double oix[kContactBatch], oiy[kContactBatch], oiz[kContactBatch];  // clumps only
  alignas(64) double ojx[kContactBatch], ojy[kContactBatch], ojz[kContactBatch];
  alignas(64) double hx[kContactBatch], hy[kContactBatch], hz[kContactBatch];  // history in and out
  alignas(64) double e_star[kContactBatch], g_star[kContactBatch], damping[kContactBatch];
  alignas(64) double friction[kContactBatch], rolling[kContactBatch], cohesion[kContactBatch];
  // Outputs: force on i (j gets the opposite), torques on i and j about their centres of mass,
  // and overlap / R* for the overlap bound.
  alignas(64) double fx[kContactBatch], fy[kContactBatch], fz[kContactBatch];
  alignas(64) double tix[kContactBatch], tiy[kContactBatch], tiz[kContactBatch];
  alignas(64) double tjx[kContactBatch], tjy[kContactBatch], tjz[kContactBatch];
  alignas(64) double overlap_ratio[kContactBatch];
  // Book-keeping for the scatter.
  std::uint32_t pair[kContactBatch], body_i[kContactBatch], body_j[kContactBatch], sphere_i[kContactBatch];
};

// Evaluates every contact of the batch with the contact law (contact_law.hpp) and the rolling
// and cohesion models of contact_models.hpp. `Clumps`: use the o_i, o_j offsets (multisphere
// grains). The scalar paths evaluate the same law, so a contact gives the same force either way
// (tested in tests/dem/kernel_test.cpp).
template <bool Clumps, class Rolling, class Cohesion>
void hertz_mindlin_batch(ContactBatch& b, double dt);

}  // namespace helica
