#include "dem/clump_rotation.hpp"

#include <cmath>

namespace helica {

namespace {

// The step on plain doubles, shared by the block (Exact = false: series only, `large` set
// beyond its range) and the single body (Exact = true: sin and cos there), so both give the
// same bits wherever the series is used.
struct Q {
  double w, x, y, z;
};
struct M {  // a rotation matrix, row-major (plain fields, so the vectoriser keeps them in registers)
  double m0, m1, m2, m3, m4, m5, m6, m7, m8;
};

[[gnu::always_inline]] inline M to_matrix(const Q& q) {
  const double tx = 2.0 * q.x, ty = 2.0 * q.y, tz = 2.0 * q.z;
  const double twx = tx * q.w, twy = ty * q.w, twz = tz * q.w;
  const double txx = tx * q.x, txy = ty * q.x, txz = tz * q.x;
  const double tyy = ty * q.y, tyz = tz * q.y, tzz = tz * q.z;
  return M{1.0 - (tyy + tzz), txy - twz, txz + twy,  //
           txy + twz, 1.0 - (txx + tzz), tyz - twx,  //
           txz - twy, tyz + twx, 1.0 - (txx + tyy)};
}

// out = R diag(i) R^T v, or with Inverse R diag(j) R^T v for the inverse moments j = 1 / i
// (R I R^T and R I^-1 R^T; the caller divides once for the three maps of a step).
template <bool Inverse>
[[gnu::always_inline]] inline void inertia_map(const M& m, double ix, double iy, double iz, double vx,
                                               double vy, double vz, double& ox, double& oy, double& oz) {
  double a = m.m0 * vx + m.m3 * vy + m.m6 * vz;
  double b = m.m1 * vx + m.m4 * vy + m.m7 * vz;
  double c = m.m2 * vx + m.m5 * vy + m.m8 * vz;
  if constexpr (Inverse) {
    a *= ix, b *= iy, c *= iz;  // ix, iy, iz hold the inverse moments here
  } else {
    a *= ix, b *= iy, c *= iz;
  }
  ox = m.m0 * a + m.m1 * b + m.m2 * c;
  oy = m.m3 * a + m.m4 * b + m.m5 * c;
  oz = m.m6 * a + m.m7 * b + m.m8 * c;
}

// Where one Newton step normalises a quaternion to round-off (see rotate).
constexpr double kNearUnit = 1e-8;

// exp map of the rotation vector (x, y, z) times q, normalised. Returns false (Exact = false)
// where the angle is beyond the series' range.
template <bool Exact>
[[gnu::always_inline]] inline bool rotate(double x, double y, double z, const Q& q, Q& out) {
  const double angle2 = x * x + y * y + z * z;
  const bool series = angle2 < 1e-4;
  double c, s;  // cos(angle/2), sin(angle/2)/angle
  const double h2 = 0.25 * angle2;
  // The series' coefficients as products: a division each was 10 of the 27 per body (the
  // vectorised loop is bound by the chain of its divisions).
  c = 1.0 - h2 * 0.5 + h2 * h2 * (1.0 / 24.0) - h2 * h2 * h2 * (1.0 / 720.0);
  s = 0.5 * (1.0 - h2 * (1.0 / 6.0) + h2 * h2 * (1.0 / 120.0) - h2 * h2 * h2 * (1.0 / 5040.0));
  if constexpr (Exact) {
    if (!series) {
      const double angle = std::sqrt(angle2);
      c = std::cos(0.5 * angle);
      s = std::sin(0.5 * angle) / angle;
    }
  }
  const double pw = c, px = x * s, py = y * s, pz = z * s;
  const double rw = pw * q.w - px * q.x - py * q.y - pz * q.z;
  const double rx = pw * q.x + px * q.w + py * q.z - pz * q.y;
  const double ry = pw * q.y + py * q.w + pz * q.x - px * q.z;
  const double rz = pw * q.z + pz * q.w + px * q.y - py * q.x;
  // The product of two unit quaternions is unit to a few ulp: one Newton step from 1 for
  // 1 / sqrt(n2) is then exact to below an ulp (its error is 3/8 (n2 - 1)^2), without the
  // square root and the division, the two slowest operations of the block's loop. Further off
  // (never in a step from a normalised q), the square root: the block flags the body.
  const double n2 = rw * rw + rx * rx + ry * ry + rz * rz;
  const bool near_unit = std::abs(n2 - 1.0) < kNearUnit;
  double inv_n = 1.5 - 0.5 * n2;
  if constexpr (Exact) {
    if (!near_unit) inv_n = 1.0 / std::sqrt(n2);
  }
  out = Q{rw * inv_n, rx * inv_n, ry * inv_n, rz * inv_n};
  return Exact || (series & near_unit);
}

// Implicit-midpoint-style rotation at constant angular momentum L: the angular velocity at
// the mid-step orientation drives the whole-step rotation.
template <bool Exact>
[[gnu::always_inline]] inline bool step_one(Q& q, double& wx, double& wy, double& wz, double tx, double ty,
                                            double tz, double ix, double iy, double iz, double dt, M& r1) {
  const double half = 0.5 * dt;
  const M r0 = to_matrix(q);
  const double dlx = half * tx, dly = half * ty, dlz = half * tz;
  double lx, ly, lz;
  inertia_map<false>(r0, ix, iy, iz, wx, wy, wz, lx, ly, lz);
  lx += dlx, ly += dly, lz += dlz;
  const double jx = 1.0 / ix, jy = 1.0 / iy, jz = 1.0 / iz;  // for the three inverse maps
  double ux, uy, uz;
  inertia_map<true>(r0, jx, jy, jz, dlx, dly, dlz, ux, uy, uz);
  const double w0x = wx + ux, w0y = wy + uy, w0z = wz + uz;
  Q q_mid;
  const bool ok_mid = rotate<Exact>(w0x * half, w0y * half, w0z * half, q, q_mid);
  const M rm = to_matrix(q_mid);
  double wmx, wmy, wmz;
  inertia_map<true>(rm, jx, jy, jz, lx, ly, lz, wmx, wmy, wmz);
  Q q1;
  const bool ok_end = rotate<Exact>(wmx * dt, wmy * dt, wmz * dt, q, q1);
  r1 = to_matrix(q1);
  inertia_map<true>(r1, jx, jy, jz, lx, ly, lz, wx, wy, wz);
  q = q1;
  return ok_mid & ok_end;  // no short circuit: a branch would stop the vectorisation
}

// The spin change of a half kick, R I^-1 R^T (T half_dt) with R of q: the blocks' kick, the
// fused kick and rotation, and the one-body kick share it, so they give the same bits.
[[gnu::always_inline]] inline void half_kick_spin(const Q& q, double ix, double iy, double iz, double tx, double ty,
                                                  double tz, double half_dt, double& ux, double& uy, double& uz) {
  inertia_map<true>(to_matrix(q), 1.0 / ix, 1.0 / iy, 1.0 / iz, half_dt * tx, half_dt * ty, half_dt * tz, ux, uy, uz);
}

// A block body's outputs of step_one.
[[gnu::always_inline]] inline void store_step(ClumpBlock& b, std::size_t k, const Q& q, double wx, double wy, double wz,
                                              const M& r1, bool ok) {
  b.qw[k] = q.w, b.qx[k] = q.x, b.qy[k] = q.y, b.qz[k] = q.z;
  b.wx[k] = wx, b.wy[k] = wy, b.wz[k] = wz;
  b.r[0][k] = r1.m0, b.r[1][k] = r1.m1, b.r[2][k] = r1.m2;
  b.r[3][k] = r1.m3, b.r[4][k] = r1.m4, b.r[5][k] = r1.m5;
  b.r[6][k] = r1.m6, b.r[7][k] = r1.m7, b.r[8][k] = r1.m8;
  b.large[k] = ok ? 0 : 1;
}

// One clone per instruction set, as for the contact batch (contact_batch.cpp).
#if defined(HELICA_NATIVE_BUILD) || !defined(__x86_64__)
#define HELICA_CLUMP_CLONES
#else
#define HELICA_CLUMP_CLONES __attribute__((target_clones("default", "avx2", "arch=x86-64-v4")))
#endif

HELICA_CLUMP_CLONES void rotate_block(ClumpBlock& b, double dt) {
  const std::size_t n = b.size;
#pragma omp simd
  for (std::size_t k = 0; k < n; ++k) {
    Q q{b.qw[k], b.qx[k], b.qy[k], b.qz[k]};
    double wx = b.wx[k], wy = b.wy[k], wz = b.wz[k];
    M r1;
    const bool ok = step_one<false>(q, wx, wy, wz, b.tx[k], b.ty[k], b.tz[k], b.ix[k], b.iy[k], b.iz[k], dt, r1);
    store_step(b, k, q, wx, wy, wz, r1, ok);
  }
}

// The second half kick of one step and the first half kick, drift and rotation of the next,
// with the operations of kick_block and rotate_block in their order, so the same bits; in one
// loop the compiler evaluates their common part once (R of q, the inverse moments, the spin
// change of half a step's torque): three divisions per body instead of six.
HELICA_CLUMP_CLONES void kick_and_rotate_block(ClumpBlock& b, double dt) {
  const std::size_t n = b.size;
  const double half_dt = 0.5 * dt;
#pragma omp simd
  for (std::size_t k = 0; k < n; ++k) {
    Q q{b.qw[k], b.qx[k], b.qy[k], b.qz[k]};
    double ux, uy, uz;
    half_kick_spin(q, b.ix[k], b.iy[k], b.iz[k], b.tx[k], b.ty[k], b.tz[k], half_dt, ux, uy, uz);
    double wx = b.wx[k] + ux, wy = b.wy[k] + uy, wz = b.wz[k] + uz;
    M r1;
    const bool ok = step_one<false>(q, wx, wy, wz, b.tx[k], b.ty[k], b.tz[k], b.ix[k], b.iy[k], b.iz[k], dt, r1);
    store_step(b, k, q, wx, wy, wz, r1, ok);
  }
}

HELICA_CLUMP_CLONES void kick_block(ClumpBlock& b, double half_dt) {
  const std::size_t n = b.size;
#pragma omp simd
  for (std::size_t k = 0; k < n; ++k) {
    double ux, uy, uz;
    half_kick_spin(Q{b.qw[k], b.qx[k], b.qy[k], b.qz[k]}, b.ix[k], b.iy[k], b.iz[k], b.tx[k], b.ty[k], b.tz[k], half_dt,
                   ux, uy, uz);
    b.wx[k] += ux;
    b.wy[k] += uy;
    b.wz[k] += uz;
  }
}

}  // namespace

void rotate_clumps(ClumpBlock& block, double dt) { rotate_block(block, dt); }
void kick_clumps(ClumpBlock& block, double half_dt) { kick_block(block, half_dt); }
void kick_and_rotate_clumps(ClumpBlock& block, double dt) { kick_and_rotate_block(block, dt); }

void kick_clump(const Quat& q, Vec3& w, const Vec3& torque, const Vec3& inertia, double half_dt) {
  double ux, uy, uz;
  half_kick_spin(Q{q.w(), q.x(), q.y(), q.z()}, inertia.x(), inertia.y(), inertia.z(), torque.x(), torque.y(),
                 torque.z(), half_dt, ux, uy, uz);
  w = Vec3(w.x() + ux, w.y() + uy, w.z() + uz);
}

void rotate_clump(Quat& q, Vec3& w, const Vec3& torque, const Vec3& inertia, double dt, Mat3& r1) {
  Q p{q.w(), q.x(), q.y(), q.z()};
  M r;
  step_one<true>(p, w.x(), w.y(), w.z(), torque.x(), torque.y(), torque.z(), inertia.x(), inertia.y(), inertia.z(),
                 dt, r);
  q = Quat(p.w, p.x, p.y, p.z);
  r1 << r.m0, r.m1, r.m2, r.m3, r.m4, r.m5, r.m6, r.m7, r.m8;
}

}  // namespace helica
