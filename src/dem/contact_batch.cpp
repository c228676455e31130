#include "dem/contact_batch.hpp"

#include <cmath>

namespace helica {

namespace {

// Branch-free: every lane computes every path and selects, so the loop vectorises. Divisions
// whose result a lane does not use get a safe denominator instead of producing inf/NaN.
template <bool Clumps, bool Rolling>
[[gnu::always_inline]] inline void batch_kernel(ContactBatch& b, double dt) {
  const std::size_t n = b.size;
#pragma omp simd
  for (std::size_t k = 0; k < n; ++k) {
    const double dist = std::sqrt(b.dist2[k]);
    const double inv_dist = 1.0 / dist;
    const double nx = b.dx[k] * inv_dist, ny = b.dy[k] * inv_dist, nz = b.dz[k] * inv_dist;
    const double ri = b.ri[k], rj = b.rj[k];
    const double rsum = ri + rj;
    // Pairs not touching give zero loads and a cleared history (overlap 0 keeps every term finite).
    const bool touch = b.dist2[k] < rsum * rsum;
    const double overlap = touch ? rsum - dist : 0.0;
    const double arm_i = ri - 0.5 * overlap, arm_j = rj - 0.5 * overlap;
    double lix = arm_i * nx, liy = arm_i * ny, liz = arm_i * nz;
    double ljx = -arm_j * nx, ljy = -arm_j * ny, ljz = -arm_j * nz;
    double lever_i = arm_i, lever_j = arm_j;
    if constexpr (Clumps) {
      lix += b.oix[k];
      liy += b.oiy[k];
      liz += b.oiz[k];
      ljx += b.ojx[k];
      ljy += b.ojy[k];
      ljz += b.ojz[k];
      lever_i = std::sqrt(lix * lix + liy * liy + liz * liz);
      lever_j = std::sqrt(ljx * ljx + ljy * ljy + ljz * ljz);
    }
    const double wix = b.wix[k], wiy = b.wiy[k], wiz = b.wiz[k];
    const double wjx = b.wjx[k], wjy = b.wjy[k], wjz = b.wjz[k];
    // v_rel = (v_i + w_i x l_i) - (v_j + w_j x l_j)
    const double vrx = b.vx[k] + (wiy * liz - wiz * liy) - (wjy * ljz - wjz * ljy);
    const double vry = b.vy[k] + (wiz * lix - wix * liz) - (wjz * ljx - wjx * ljz);
    const double vrz = b.vz[k] + (wix * liy - wiy * lix) - (wjx * ljy - wjy * ljx);
    // r_j = m_j = 0: a wall (a plane through the contact point that does not move).
    const double r_eff = rj > 0.0 ? ri * rj / rsum : ri;
    const double mi = b.mi[k], mj = b.mj[k];
    const double m_eff = mj > 0.0 ? mi * mj / (mi + mj) : mi;
    const double e_star = b.e_star[k];
    const double contact_radius = std::sqrt(r_eff * overlap);
    const double s_n = 2.0 * e_star * contact_radius;
    const double s_t = 8.0 * b.g_star[k] * contact_radius;
    const double v_n = vrx * nx + vry * ny + vrz * nz;
    const double f_elastic = (4.0 / 3.0) * e_star * contact_radius * overlap;
    const double gamma_n = b.damping[k] * std::sqrt(s_n * m_eff);
    const double f_n = f_elastic + gamma_n * v_n;
    const double vtx = vrx - v_n * nx, vty = vry - v_n * ny, vtz = vrz - v_n * nz;
    // History rotated into the contact plane keeping its length, then advanced.
    double hx = b.hx[k], hy = b.hy[k], hz = b.hz[k];
    const double old2 = hx * hx + hy * hy + hz * hz;
    const double hn = hx * nx + hy * ny + hz * nz;
    hx -= hn * nx;
    hy -= hn * ny;
    hz -= hn * nz;
    const double new2 = hx * hx + hy * hy + hz * hz;
    const double keep = new2 > 0.0 ? std::sqrt(old2 / (new2 > 0.0 ? new2 : 1.0)) : 1.0;
    hx = hx * keep + vtx * dt;
    hy = hy * keep + vty * dt;
    hz = hz * keep + vtz * dt;
    const double gamma_t = b.damping[k] * std::sqrt(s_t * m_eff);
    double ftx = -s_t * hx - gamma_t * vtx, fty = -s_t * hy - gamma_t * vty, ftz = -s_t * hz - gamma_t * vtz;
    const double limit = b.friction[k] * std::abs(f_n);
    const double ft2 = ftx * ftx + fty * fty + ftz * ftz;
    const bool slide = ft2 > limit * limit;
    const double cut = slide ? limit / std::sqrt(slide ? ft2 : 1.0) : 1.0;
    ftx *= cut;
    fty *= cut;
    ftz *= cut;
    const double inv_st = 1.0 / s_t;
    b.hx[k] = touch ? (slide ? -ftx * inv_st : hx) : 0.0;
    b.hy[k] = touch ? (slide ? -fty * inv_st : hy) : 0.0;
    b.hz[k] = touch ? (slide ? -ftz * inv_st : hz) : 0.0;
    const double fx = -f_n * nx + ftx, fy = -f_n * ny + fty, fz = -f_n * nz + ftz;
    b.fx[k] = fx;
    b.fy[k] = fy;
    b.fz[k] = fz;
    double rx = 0, ry = 0, rz = 0;  // rolling torque per unit lever on i
    if constexpr (Rolling) {
      const double wrx = wix - wjx, wry = wiy - wjy, wrz = wiz - wjz;
      const double w = std::sqrt(wrx * wrx + wry * wry + wrz * wrz);
      const double mag = b.rolling[k] * std::abs(f_n);
      // Capped at what stops the relative spin within the step (docs/dem.md).
      const double denom = dt * (lever_i * b.inv_ii[k] + lever_j * b.inv_ij[k]);
      const bool on = w > 0.0 && b.rolling[k] > 0.0;
      const double factor = mag * denom > w ? 1.0 / denom : mag / (on ? w : 1.0);
      const double s = on ? -factor : 0.0;
      rx = s * wrx;
      ry = s * wry;
      rz = s * wrz;
    }
    if constexpr (Clumps) {
      b.tix[k] = (liy * fz - liz * fy) + lever_i * rx;
      b.tiy[k] = (liz * fx - lix * fz) + lever_i * ry;
      b.tiz[k] = (lix * fy - liy * fx) + lever_i * rz;
      b.tjx[k] = -(ljy * fz - ljz * fy) - lever_j * rx;
      b.tjy[k] = -(ljz * fx - ljx * fz) - lever_j * ry;
      b.tjz[k] = -(ljx * fy - ljy * fx) - lever_j * rz;
    } else {
      const double cx = ny * fz - nz * fy, cy = nz * fx - nx * fz, cz = nx * fy - ny * fx;
      b.tix[k] = lever_i * (cx + rx);
      b.tiy[k] = lever_i * (cy + ry);
      b.tiz[k] = lever_i * (cz + rz);
      b.tjx[k] = lever_j * (cx - rx);
      b.tjy[k] = lever_j * (cy - ry);
      b.tjz[k] = lever_j * (cz - rz);
    }
    b.overlap_ratio[k] = overlap / r_eff;
  }
}

// One clone per instruction set: the loader picks AVX-512, AVX2 or the baseline at run time,
// so a portable build still gets wide vectors. -ffp-contract=off (CMakeLists.txt) and IEEE
// sqrt/div make every clone give the same bits. A -march=native build compiles for the
// machine alone (GCC 12 does not vectorise an x86-64-v4 clone inside a native build).
#if defined(HELICA_NATIVE_BUILD) || !defined(__x86_64__)
#define HELICA_BATCH_CLONES
#else
#define HELICA_BATCH_CLONES __attribute__((target_clones("default", "avx2", "arch=x86-64-v4")))
#endif

HELICA_BATCH_CLONES void batch_spheres_rolling(ContactBatch& b, double dt) { batch_kernel<false, true>(b, dt); }
HELICA_BATCH_CLONES void batch_spheres_plain(ContactBatch& b, double dt) { batch_kernel<false, false>(b, dt); }
HELICA_BATCH_CLONES void batch_clumps_rolling(ContactBatch& b, double dt) { batch_kernel<true, true>(b, dt); }
HELICA_BATCH_CLONES void batch_clumps_plain(ContactBatch& b, double dt) { batch_kernel<true, false>(b, dt); }

}  // namespace

template <>
void hertz_mindlin_batch<false, true>(ContactBatch& b, double dt) {
  batch_spheres_rolling(b, dt);
}
template <>
void hertz_mindlin_batch<false, false>(ContactBatch& b, double dt) {
  batch_spheres_plain(b, dt);
}
template <>
void hertz_mindlin_batch<true, true>(ContactBatch& b, double dt) {
  batch_clumps_rolling(b, dt);
}
template <>
void hertz_mindlin_batch<true, false>(ContactBatch& b, double dt) {
  batch_clumps_plain(b, dt);
}

}  // namespace helica
