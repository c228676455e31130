#include "dem/contact_batch.hpp"

#include <cmath>

#include "dem/contact_law.hpp"

namespace helica {

namespace {

// The contact geometry of each lane (normal, overlap, lever arms, relative velocity at the
// contact point), the law (contact_law.hpp), then the torques about the centres of mass.
// Branch-free: every lane computes every path and selects, so the loop vectorises. Divisions
// whose result a lane does not use get a safe denominator instead of producing inf/NaN.
template <bool Clumps, class Rolling, class Cohesion>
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
    const ContactLawIn in{overlap,      nx,           ny,           nz,           vrx,          vry,
                          vrz,          wix - wjx,    wiy - wjy,    wiz - wjz,    r_eff,        m_eff,
                          ri,           rj,           lever_i,      lever_j,      b.inv_ii[k],  b.inv_ij[k],
                          dt,           b.e_star[k],  b.g_star[k],  b.damping[k], b.friction[k], b.rolling[k],
                          b.cohesion[k], b.hx[k],     b.hy[k],      b.hz[k]};
    ContactLawOut out;
    contact_law<Rolling, Cohesion>(in, out);
    // Pairs not touching give zero loads (overlap 0) and a cleared history.
    b.hx[k] = touch ? out.hx : 0.0;
    b.hy[k] = touch ? out.hy : 0.0;
    b.hz[k] = touch ? out.hz : 0.0;
    const double fx = out.fx, fy = out.fy, fz = out.fz;
    b.fx[k] = fx;
    b.fy[k] = fy;
    b.fz[k] = fz;
    const double rx = out.rx, ry = out.ry, rz = out.rz;  // rolling torque per unit lever on i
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

// One clone function per geometry and contact model, each registered contact model pair
// (contact_models.hpp) listed once here.
#define HELICA_BATCH_FUNCTIONS(name, rolling, cohesion)                                            \
  HELICA_BATCH_CLONES void batch_spheres_##name(ContactBatch& b, double dt) {                       \
    batch_kernel<false, rolling, cohesion>(b, dt);                                                \
  }                                                                                               \
  HELICA_BATCH_CLONES void batch_clumps_##name(ContactBatch& b, double dt) {                        \
    batch_kernel<true, rolling, cohesion>(b, dt);                                                 \
  }
HELICA_BATCH_FUNCTIONS(rolling, RollingConstantTorqueModel, CohesionNoneModel)
HELICA_BATCH_FUNCTIONS(plain, RollingNoneModel, CohesionNoneModel)
HELICA_BATCH_FUNCTIONS(rolling_sjkr, RollingConstantTorqueModel, CohesionSjkrModel)
HELICA_BATCH_FUNCTIONS(plain_sjkr, RollingNoneModel, CohesionSjkrModel)
#undef HELICA_BATCH_FUNCTIONS

}  // namespace

#define HELICA_BATCH_ENTRY(name, rolling, cohesion)                                                \
  template <>                                                                                     \
  void hertz_mindlin_batch<false, rolling, cohesion>(ContactBatch & b, double dt) {               \
    batch_spheres_##name(b, dt);                                                                  \
  }                                                                                               \
  template <>                                                                                     \
  void hertz_mindlin_batch<true, rolling, cohesion>(ContactBatch & b, double dt) {                \
    batch_clumps_##name(b, dt);                                                                   \
  }
HELICA_BATCH_ENTRY(rolling, RollingConstantTorqueModel, CohesionNoneModel)
HELICA_BATCH_ENTRY(plain, RollingNoneModel, CohesionNoneModel)
HELICA_BATCH_ENTRY(rolling_sjkr, RollingConstantTorqueModel, CohesionSjkrModel)
HELICA_BATCH_ENTRY(plain_sjkr, RollingNoneModel, CohesionSjkrModel)
#undef HELICA_BATCH_ENTRY

}  // namespace helica
