// The DemWorld's fast force pass: grain pairs in vectorised batches per force chunk, walls and
// meshes, then the finish (spills, gravity, drag, second half kick, and the next drift ahead).
#include "dem/world.hpp"

#include <algorithm>
#include <chrono>
#include <cstring>

#include <fmt/format.h>
#include <omp.h>
#if defined(__AVX__)
#include <immintrin.h>
#endif

#include "core/error.hpp"
#include "core/wall_clock.hpp"
#include "dem/clump_rotation.hpp"

namespace helica {

namespace {

// How far ahead in a neighbour list the force pass prefetches the partner grain (16: best of
// 16 / 24 / 32 at 200k grains on the 2-core bench VM).
constexpr std::uint32_t kPrefetchPairsAhead = 16;
constexpr std::uint32_t kPrefetchBodyPairsAhead = 8;

// Four doubles as one vector (GCC's vector extension: AVX on -march=native builds, pairs of SSE2
// registers in the portable one), for a body pair's 2 x 2 sphere distances.
using Lanes4 = double __attribute__((vector_size(32)));
using LaneMask4 = std::int64_t __attribute__((vector_size(32)));
// For a body pair's touching mask, its slots in order (the first popcount lanes), e.g. 0b1010 ->
// 1, 3: appended to the touching list in one write.
using SlotLanes = std::uint32_t __attribute__((vector_size(16)));
constexpr SlotLanes kTouchingSlots[16] = {
    {0, 0, 0, 0}, {0, 0, 0, 0}, {1, 0, 0, 0}, {0, 1, 0, 0}, {2, 0, 0, 0}, {0, 2, 0, 0}, {1, 2, 0, 0}, {0, 1, 2, 0},
    {3, 0, 0, 0}, {0, 3, 0, 0}, {1, 3, 0, 0}, {0, 1, 3, 0}, {2, 3, 0, 0}, {0, 2, 3, 0}, {1, 2, 3, 0}, {0, 1, 2, 3}};
inline unsigned lane_bits(LaneMask4 m) {
#if defined(__AVX__)
  return static_cast<unsigned>(_mm256_movemask_pd(reinterpret_cast<__m256d>(m)));
#else
  return static_cast<unsigned>((m[0] & 1) | (m[1] & 2) | (m[2] & 4) | (m[3] & 8));
#endif
}
// PartnerPrefetch::automatic prefetches from this many spheres on. On the Zen 5 bench VM the
// 50k sphere bed ran 6.6 % faster without, the 50k bisphere bed (100k spheres) 3.2 %, and the
// 200k sphere bed the same within 1 %; on a Zen 3 VM the prefetch paid at 200k (+26 %).
constexpr std::size_t kPrefetchFromSpheres = 150000;

// A batch slot's material-pair parameters (grain pairs of a mixed bed, walls).
[[gnu::always_inline]] inline void fill_pair_params(ContactBatch& b, std::size_t k, const PairParams& pp) {
  b.e_star[k] = pp.e_star;
  b.g_star[k] = pp.g_star;
  b.damping[k] = pp.damping_factor;
  b.friction[k] = pp.friction;
  b.rolling[k] = pp.rolling_friction;
  b.cohesion[k] = pp.cohesion_energy_density;
}

// Where a grain-pair batch slot reads its partner's values (sphere j, body bj).
struct PartnerArrays {
  const double* radius;          // per sphere
  const std::int32_t* material;  // per sphere
  const double* mass;            // per body
  const double* inv_inertia;     // per body
  const Vec3* v;                 // per body
  const Vec3* w;                 // per body
};

// Batch slot k for sphere pair p: sphere i of body bi, whose values the caller has at hand,
// and sphere j of body bj, read from `partner`; d = x_j - x_i, h the tangential history.
// `params_i` is the pair table's row of i's material, null where every slot already holds
// the one pair of a single-material bed. The sphere rows and the bisphere body pairs fill
// through this. Scalars, not Vec3 references, for d: a reference made GCC keep the partner's
// position on the stack and read it back, a store-to-load round trip before the contact test.
[[gnu::always_inline]] inline void fill_grain_slot(ContactBatch& b, std::size_t k, std::uint32_t p, std::uint32_t i,
                                                   std::uint32_t bi, std::uint32_t j, std::uint32_t bj, double dx,
                                                   double dy, double dz, double dist2, double ri, double mbi,
                                                   double inv_ii, double vix, double viy, double viz, double wix,
                                                   double wiy, double wiz, const Vec3& h, const PartnerArrays& partner,
                                                   const PairParams* params_i) {
  b.dx[k] = dx;
  b.dy[k] = dy;
  b.dz[k] = dz;
  b.dist2[k] = dist2;
  b.ri[k] = ri;
  b.rj[k] = partner.radius[j];
  b.mi[k] = mbi;
  b.mj[k] = partner.mass[bj];
  b.inv_ii[k] = inv_ii;
  b.inv_ij[k] = partner.inv_inertia[bj];
  // The row side's velocities as scalars and the partner's read in place: Vec3 copies went
  // through the stack (a 16-byte store, then 8-byte loads), ~3 % of the sphere bed's loop.
  const double* const vj = partner.v[bj].data();
  b.vx[k] = vix - vj[0];
  b.vy[k] = viy - vj[1];
  b.vz[k] = viz - vj[2];
  const double* const wj = partner.w[bj].data();
  b.wix[k] = wix;
  b.wiy[k] = wiy;
  b.wiz[k] = wiz;
  b.wjx[k] = wj[0];
  b.wjy[k] = wj[1];
  b.wjz[k] = wj[2];
  b.hx[k] = h.x();
  b.hy[k] = h.y();
  b.hz[k] = h.z();
  if (params_i != nullptr) fill_pair_params(b, k, params_i[partner.material[j]]);
  b.pair[k] = p;
  b.body_i[k] = bi;
  b.body_j[k] = bj;
  b.sphere_i[k] = i;
}

// A clump slot's lever arms: each sphere's centre from its body's centre of mass.
[[gnu::always_inline]] inline void fill_lever_arms(ContactBatch& b, std::size_t k, const Vec3& oi, const Vec3& oj) {
  b.oix[k] = oi.x();
  b.oiy[k] = oi.y();
  b.oiz[k] = oi.z();
  b.ojx[k] = oj.x();
  b.ojy[k] = oj.y();
  b.ojz[k] = oj.z();
}

}  // namespace

bool DemWorld::prefetch_partners() const {
  switch (model_.settings.prefetch) {
    case PartnerPrefetch::on: return true;
    case PartnerPrefetch::off: return false;
    case PartnerPrefetch::automatic: break;
  }
  return state_.sphere_count() >= kPrefetchFromSpheres;
}

template <bool Spheres, class Rolling, class Cohesion, bool Prefetch>
void DemWorld::force_chunk(std::size_t chunk, std::vector<MeshContact>& contacts, ForceScan& scan) {
  auto& st = state_;
  auto& nl = st.neighbours;
  const double dt = model_.settings.time_step;
  const std::uint32_t b_begin = scratch_.chunk_body[chunk], b_end = scratch_.chunk_body[chunk + 1];
  if (b_begin == b_end) return;
  const std::uint32_t s_begin = st.body_first_sphere[b_begin];
  const std::uint32_t s_end = st.body_first_sphere[b_end - 1] + st.body_sphere_count[b_end - 1];
  Vec3* const force = st.body_force.data();
  Vec3* const torque = st.body_torque.data();
  Vec3* const spill_f = scratch_.spill_force[chunk].data();
  Vec3* const spill_t = scratch_.spill_torque[chunk].data();
  if (scratch_.frozen > 0) {
    // The other bodies' loads are zero and stay so (scratch_.loaded_bodies).
    for (std::uint32_t k = scratch_.chunk_loaded[chunk]; k < scratch_.chunk_loaded[chunk + 1]; ++k) {
      force[scratch_.loaded_bodies[k]].setZero();
      torque[scratch_.loaded_bodies[k]].setZero();
    }
    // Only loaded bodies take loads from this chunk: their spill entries are the only ones a
    // step writes, so the only ones to clear (a long bed's spill spans thousands of frozen
    // bodies). An entry left from before the loaded set last changed is never read
    // (finish_chunk adds the loaded bodies' entries only).
    const std::uint32_t last = b_end + static_cast<std::uint32_t>(scratch_.spill_force[chunk].size());
    for (std::size_t k = scratch_.chunk_loaded[chunk + 1]; k < scratch_.loaded_bodies.size() && scratch_.loaded_bodies[k] < last; ++k) {
      spill_f[scratch_.loaded_bodies[k] - b_end].setZero();
      spill_t[scratch_.loaded_bodies[k] - b_end].setZero();
    }
  } else {
    std::fill(force + b_begin, force + b_end, Vec3::Zero());
    std::fill(torque + b_begin, torque + b_end, Vec3::Zero());
    std::fill(scratch_.spill_force[chunk].begin(), scratch_.spill_force[chunk].end(), Vec3::Zero());
    std::fill(scratch_.spill_torque[chunk].begin(), scratch_.spill_torque[chunk].end(), Vec3::Zero());
  }
  const bool any_frozen = scratch_.frozen > 0;
  const std::uint8_t* const active = scratch_.sphere_active.data();
  const Vec3* const sx = st.sphere_x.data();
  const double* const sr = st.sphere_radius.data();
  const Vec3* const bv = st.body_v.data();
  const Vec3* const bw = st.body_w.data();
  const double* const bm = st.body_mass.data();
  const double* const inv_inertia = scratch_.body_inv_inertia.data();
  const PartnerArrays partner{sr, st.sphere_material.data(), bm, inv_inertia, bv, bw};

  // Touching grain pairs are collected into a batch and evaluated together by the vectorised
  // law (contact_batch.hpp); walls and meshes, a few per grain, are evaluated one by one.
  ContactBatch& batch = *scratch_.chunk_batch[chunk];
  // Raw pointers, so the compiler need not reload them after every store into the batch.
  const std::uint32_t* const pair_start = nl.pair_start.data();
  const std::uint32_t* const pair_j = nl.pair_j.data();
  ContactHistory* const history = nl.pair_history.data();
  const std::uint32_t* const sphere_body = st.sphere_body.data();
  const std::int32_t* const material = st.sphere_material.data();
  const Vec3* const bx = st.body_x.data();
  const PairParams* const pair_table = model_.pair_table.data();
  const std::size_t n_materials = model_.materials.size();
  std::size_t nk = 0;  // contacts in the batch
  // The chunk's last pair (the prefetch look-ahead stops there); unused when it has none.
  const std::uint32_t p_last = std::max(pair_start[s_end], 1u) - 1;
  // All grains of one material (the common case): the pair parameters are written into
  // every slot once here instead of once per pair.
  const bool uniform = scratch_.grain_material >= 0;
  if (uniform) {
    const PairParams& pp = model_.pair(scratch_.grain_material, scratch_.grain_material);
    std::fill_n(batch.e_star, kContactBatch, pp.e_star);
    std::fill_n(batch.g_star, kContactBatch, pp.g_star);
    std::fill_n(batch.damping, kContactBatch, pp.damping_factor);
    std::fill_n(batch.friction, kContactBatch, pp.friction);
    std::fill_n(batch.rolling, kContactBatch, pp.rolling_friction);
    std::fill_n(batch.cohesion, kContactBatch, pp.cohesion_energy_density);
  }
  auto flush = [&]() {
    batch.size = nk;
    hertz_mindlin_batch<!Spheres, Rolling, Cohesion>(batch, dt);
    for (std::size_t k = 0; k < nk; ++k) {
      history[batch.pair[k]].tangential = Vec3(batch.hx[k], batch.hy[k], batch.hz[k]);
      const Vec3 f(batch.fx[k], batch.fy[k], batch.fz[k]);
      const std::uint32_t bi = batch.body_i[k], bj = batch.body_j[k];
      force[bi] += f;
      torque[bi] += Vec3(batch.tix[k], batch.tiy[k], batch.tiz[k]);
      const Vec3 tj(batch.tjx[k], batch.tjy[k], batch.tjz[k]);
      if (bj < b_end) {
        force[bj] -= f;
        torque[bj] += tj;
      } else {
        spill_f[bj - b_end] -= f;
        spill_t[bj - b_end] += tj;
      }
      scan.note_ratio(batch.overlap_ratio[k], batch.sphere_i[k]);
    }
    nk = 0;
  };
  // Walls go through the same law: a wall is a sphere of zero radius at the contact point
  // with infinite mass and no spin (r_j = m_j = 0 select R* = R_i, m* = m_i in the kernel).
  ContactBatch& walls = *scratch_.chunk_wall_batch[chunk];
  ContactHistory* const wall_history = nl.wall_history.data();
  const std::uint32_t* const wall_start = nl.wall_start.data();
  const std::uint16_t* const wall_index = nl.wall_index.data();
  const Wall* const wall_list = model_.walls.data();
  std::size_t nw = 0;  // contacts in the wall batch
  std::fill_n(walls.rj, kContactBatch, 0.0);
  std::fill_n(walls.mj, kContactBatch, 0.0);
  std::fill_n(walls.inv_ij, kContactBatch, 0.0);
  std::fill_n(walls.wjx, kContactBatch, 0.0);
  std::fill_n(walls.wjy, kContactBatch, 0.0);
  std::fill_n(walls.wjz, kContactBatch, 0.0);
  if constexpr (!Spheres) {
    std::fill_n(walls.ojx, kContactBatch, 0.0);
    std::fill_n(walls.ojy, kContactBatch, 0.0);
    std::fill_n(walls.ojz, kContactBatch, 0.0);
  }
  auto flush_walls = [&]() {
    walls.size = nw;
    hertz_mindlin_batch<!Spheres, Rolling, Cohesion>(walls, dt);
    for (std::size_t k = 0; k < nw; ++k) {
      wall_history[walls.pair[k]].tangential = Vec3(walls.hx[k], walls.hy[k], walls.hz[k]);
      const std::uint32_t bi = walls.body_i[k];
      force[bi] += Vec3(walls.fx[k], walls.fy[k], walls.fz[k]);
      torque[bi] += Vec3(walls.tix[k], walls.tiy[k], walls.tiz[k]);
      scan.note_ratio(walls.overlap_ratio[k], walls.sphere_i[k]);
    }
    nw = 0;
  };

  // Bispheres (grains of one or two spheres) without frozen grains: the grain pairs by body
  // pair (scratch_.body_pairs). The two bodies' spheres are contiguous, so a pair's four sphere
  // distances come without a gather of the partner, and the histories are read only for
  // the sphere pairs that touch (or touched at the last pass, to be cleared).
  const bool by_body_pair = !Spheres && !any_frozen && !scratch_.body_pair_start.empty();
  if constexpr (!Spheres) {
    if (by_body_pair) {
      const std::uint32_t* const row_start = scratch_.body_pair_start.data();
      BodyPair* const records = scratch_.body_pairs.data();
      const std::uint32_t last_sphere = static_cast<std::uint32_t>(st.sphere_count() - 1);
      const std::uint32_t row_last = std::max(row_start[b_end], 1u) - 1;  // the chunk's last record
      // The chunk's records in one run across bodies, a block at a time, in two passes as for
      // the sphere rows: a branch-free one picks the touching sphere pairs, then the batch is
      // filled from those (a loop per body, ~4 records, missed its exit at every body).
      constexpr std::uint32_t kRecordsPerBlock = 16;
      std::uint32_t touching_slot[4 * kRecordsPerBlock + 3];  // record << 2 | slot, room for a last write of four
      const std::uint32_t r_chunk_end = row_start[b_end];
      for (std::uint32_t r_block = row_start[b_begin]; r_block < r_chunk_end; r_block += kRecordsPerBlock) {
        const std::uint32_t r_stop = std::min(r_chunk_end, r_block + kRecordsPerBlock);
        std::uint32_t n_touching = 0;
        for (std::uint32_t r = r_block; r < r_stop; ++r) {
          BodyPair& rec = records[r];
          {
            // The histories a few pairs ahead: they are read only where a pair touches, out of
            // stream order, and each would otherwise be a wait on memory.
            const BodyPair& ahead = records[std::min(r + kPrefetchBodyPairsAhead, row_last)];
            __builtin_prefetch(history + ahead.row_pair[0], 1);
            __builtin_prefetch(history + ahead.row_pair[1], 1);
            if constexpr (Prefetch) {
              // Beds beyond the caches (as the sphere rows' partner prefetch): the partner's
              // positions and radii, which the test reads first.
              __builtin_prefetch(sx + ahead.partner_sphere);
              __builtin_prefetch(sr + ahead.partner_sphere);
            }
          }
          const std::uint32_t fa = rec.row_sphere, fb = rec.partner_sphere;
          const std::uint32_t fa1 = std::min(fa + 1, last_sphere), fb1 = std::min(fb + 1, last_sphere);  // read only where present
          // The four sphere pairs in one vector (slot k: row sphere k / 2, partner sphere k % 2).
          // Read in place: Vec3 copies went through the stack (a 16-byte store, then 8-byte loads).
          const double* const xa0 = sx[fa].data();
          const double* const xa1 = sx[fa1].data();
          const double* const xb0 = sx[fb].data();
          const double* const xb1 = sx[fb1].data();
          const double ra0 = sr[fa], ra1 = sr[fa1], rb0 = sr[fb], rb1 = sr[fb1];
          const Lanes4 dx = Lanes4{xb0[0], xb1[0], xb0[0], xb1[0]} - Lanes4{xa0[0], xa0[0], xa1[0], xa1[0]};
          const Lanes4 dy = Lanes4{xb0[1], xb1[1], xb0[1], xb1[1]} - Lanes4{xa0[1], xa0[1], xa1[1], xa1[1]};
          const Lanes4 dz = Lanes4{xb0[2], xb1[2], xb0[2], xb1[2]} - Lanes4{xa0[2], xa0[2], xa1[2], xa1[2]};
          const Lanes4 rs = Lanes4{rb0, rb1, rb0, rb1} + Lanes4{ra0, ra0, ra1, ra1};
          const unsigned touch = lane_bits((dx * dx + dy * dy) + dz * dz < rs * rs) & rec.present;  // Eigen's order
          const unsigned parted = rec.held & ~touch;
          if (parted != 0) {
            // A pair out of touch has no history: cleared where it just parted (rare).
            for (unsigned q = parted; q != 0; q &= q - 1) history[rec.pair(static_cast<unsigned>(__builtin_ctz(q)))].tangential = Vec3::Zero();
          }
          rec.held = static_cast<std::uint8_t>(touch);
          // The touching slots appended at once: four entries written, popcount(touch) kept.
          const SlotLanes slots = SlotLanes{r << 2, r << 2, r << 2, r << 2} | kTouchingSlots[touch];
          std::memcpy(touching_slot + n_touching, &slots, sizeof slots);
          n_touching += static_cast<std::uint32_t>(__builtin_popcount(touch));
        }
        for (std::uint32_t t = 0; t < n_touching; ++t) {
          const std::uint32_t r = touching_slot[t] >> 2, k = touching_slot[t] & 3u;
          const BodyPair& rec = records[r];
          const std::uint32_t i = rec.row_sphere + (k >> 1), j = rec.partner_sphere + (k & 1u);
          const std::uint32_t a = sphere_body[i], bj = sphere_body[j];
          const std::uint32_t p = rec.pair(k);
          const Vec3 xi = sx[i], xj = sx[j];
          const double dx = xj.x() - xi.x(), dy = xj.y() - xi.y(), dz = xj.z() - xi.z();
          fill_grain_slot(batch, nk, p, i, a, j, bj, dx, dy, dz, (dx * dx + dy * dy) + dz * dz, sr[i], bm[a],
                          inv_inertia[a], bv[a].x(), bv[a].y(), bv[a].z(), bw[a].x(), bw[a].y(), bw[a].z(),
                          history[p].tangential, partner,
                          uniform ? nullptr : pair_table + static_cast<std::size_t>(material[i]) * n_materials);
          fill_lever_arms(batch, nk, xi - bx[a], xj - bx[bj]);
          if (++nk == kContactBatch) flush();
        }
      }
    }
  }

  // With frozen grains only the spheres that are not idle (frozen among frozen: no load, no
  // history change), from the list; otherwise every sphere of the chunk.
  const std::uint32_t* const busy = scratch_.busy_spheres.data();
  const std::uint32_t q_begin = any_frozen ? scratch_.chunk_busy[chunk] : s_begin;
  const std::uint32_t q_end = any_frozen ? scratch_.chunk_busy[chunk + 1] : s_end;
  for (std::uint32_t q = q_begin; q < q_end; ++q) {
    const std::uint32_t i = any_frozen ? busy[q] : q;
    const Vec3 xi = sx[i];
    const double ri = sr[i];
    const std::uint32_t bi = Spheres ? i : sphere_body[i];
    const int mi = material[i];
    const bool i_frozen = any_frozen && !active[i];
    const double vix = bv[bi].x(), viy = bv[bi].y(), viz = bv[bi].z();  // scalars: see fill_grain_slot
    const double wix = bw[bi].x(), wiy = bw[bi].y(), wiz = bw[bi].z();
    const double mbi = bm[bi], inv_ii = inv_inertia[bi];
    const Vec3 oi = Spheres ? Vec3::Zero() : Vec3(xi - bx[bi]);
    const PairParams* const params_i = pair_table + static_cast<std::size_t>(mi) * n_materials;
    const std::uint32_t p_end = pair_start[i + 1];
    const PairParams* const slot_params = uniform ? nullptr : params_i;
    // Batch slot k for pair p (sphere j of body bj, d = x_j - x_i) with tangential history h.
    auto fill_slot = [&](std::size_t k, std::uint32_t p, std::uint32_t j, std::uint32_t bj, double dx, double dy,
                         double dz, double dist2, const Vec3& h) {
      fill_grain_slot(batch, k, p, i, bi, j, bj, dx, dy, dz, dist2, ri, mbi, inv_ii, vix, viy, viz, wix, wiy, wiz, h, partner,
                      slot_params);
    };
    if constexpr (!Spheres) {
      // Clump spheres (unless the body pairs above took them): most candidates do not touch (the partner grain's other sphere does).
      // A branch on contact would be mispredicted often and filling every slot costs more, so
      // one branch-free pass over up to a batch of candidates picks the touching ones (and
      // clears the histories: a pair out of touch has none), and a second fills the batch.
      std::uint32_t touching_pair[kContactBatch];
      Vec3 touching_history[kContactBatch];
      for (std::uint32_t p_block = by_body_pair ? p_end : pair_start[i]; p_block < p_end; p_block += kContactBatch) {
        const std::uint32_t p_stop = std::min<std::uint32_t>(p_end, p_block + kContactBatch);
        std::uint32_t n_touching = 0;
        for (std::uint32_t p = p_block; p < p_stop; ++p) {
          const std::uint32_t j = pair_j[p];
          if constexpr (Prefetch) {
            // The candidate a few pairs ahead (as for spheres, below).
            const std::uint32_t ja = pair_j[std::min(p + kPrefetchPairsAhead, p_last)];
            __builtin_prefetch(sx + ja);
            __builtin_prefetch(sr + ja);
            __builtin_prefetch(sphere_body + ja);
          }
          const double rs = ri + sr[j];
          const bool skip = i_frozen && !active[j];  // neither moves: history kept, no load
          const bool touch = (sx[j] - xi).squaredNorm() < rs * rs && !skip;
          touching_pair[n_touching] = p;
          touching_history[n_touching] = history[p].tangential;
          if (!skip) history[p].tangential = Vec3::Zero();  // a touching pair's comes back at the flush
          n_touching += touch ? 1 : 0;
        }
        for (std::uint32_t t = 0; t < n_touching; ++t) {
          const std::uint32_t p = touching_pair[t];
          const std::uint32_t j = pair_j[p];
          const Vec3 xj = sx[j];
          const Vec3 d = xj - xi;
          const std::uint32_t bj = sphere_body[j];
          fill_slot(nk, p, j, bj, d.x(), d.y(), d.z(), d.squaredNorm(), touching_history[t]);
          fill_lever_arms(batch, nk, oi, xj - bx[bj]);
          if (++nk == kContactBatch) flush();
        }
      }
    } else {
      for (std::uint32_t p = pair_start[i]; p < p_end; ++p) {
        const std::uint32_t j = pair_j[p];
        if constexpr (Prefetch) {
          // The partner a few pairs ahead: its lines in the six arrays the pair reads and the
          // two its loads go to. Beyond the caches (200k grains and up) each of those is a miss
          // that the loop otherwise waits for.
          const std::uint32_t ja = pair_j[std::min(p + kPrefetchPairsAhead, p_last)];
          __builtin_prefetch(sx + ja);
          __builtin_prefetch(sr + ja);
          __builtin_prefetch(bv + ja);
          __builtin_prefetch(bw + ja);
          __builtin_prefetch(bm + ja);
          __builtin_prefetch(inv_inertia + ja);
          __builtin_prefetch(ja < b_end ? force + ja : spill_f + (ja - b_end), 1);
          __builtin_prefetch(ja < b_end ? torque + ja : spill_t + (ja - b_end), 1);
        }
        if (i_frozen && !active[j]) continue;  // neither moves: history kept, no load
        const Vec3 d = sx[j] - xi;
        const double dist2 = d.squaredNorm();
        const double rs = ri + sr[j];
        fill_slot(nk, p, j, j, d.x(), d.y(), d.z(), dist2, history[p].tangential);
        // A pair out of touch has no history; a touching one gets its new history at the flush.
        history[p].tangential = Vec3::Zero();
        // Only touching pairs stay in the batch (the slot is reused otherwise): a branch-free
        // compaction, since a branch on contact would be mispredicted about a third of the time.
        nk += dist2 < rs * rs ? 1 : 0;
        if (nk == kContactBatch) flush();
      }
    }
    Vec3 fi = Vec3::Zero(), ti = Vec3::Zero();
    if (!i_frozen) {
      for (std::uint32_t p = wall_start[i]; p < wall_start[i + 1]; ++p) {
        const Wall& wall = wall_list[wall_index[p]];
        Vec3 n_out;
        const double gap = wall.distance(xi, n_out);
        if (!(gap > 0.0)) {
          // Centre on or past the wall: the normal and overlap come from the signed distance.
          Vec3 f, t;
          wall_entry_forces(p, i, scan, f, t);
          fi += f;
          ti += t;
          continue;
        }
        const std::size_t k = nw;
        // d points from the centre to the contact plane; dist2 = gap^2 exactly, so |d| = gap.
        walls.dx[k] = -n_out.x() * gap;
        walls.dy[k] = -n_out.y() * gap;
        walls.dz[k] = -n_out.z() * gap;
        walls.dist2[k] = gap * gap;
        walls.ri[k] = ri;
        walls.mi[k] = mbi;
        walls.inv_ii[k] = inv_ii;
        walls.vx[k] = vix;
        walls.vy[k] = viy;
        walls.vz[k] = viz;
        walls.wix[k] = wix;
        walls.wiy[k] = wiy;
        walls.wiz[k] = wiz;
        if constexpr (!Spheres) {
          walls.oix[k] = oi.x();
          walls.oiy[k] = oi.y();
          walls.oiz[k] = oi.z();
        }
        const Vec3 h = wall_history[p].tangential;
        walls.hx[k] = h.x();
        walls.hy[k] = h.y();
        walls.hz[k] = h.z();
        wall_history[p].tangential = Vec3::Zero();
        fill_pair_params(walls, k, params_i[wall.material]);
        walls.pair[k] = p;
        walls.body_i[k] = bi;
        walls.sphere_i[k] = i;
        nw += gap < ri ? 1 : 0;
        if (nw == kContactBatch) flush_walls();
      }
    }
    for (std::uint32_t p = nl.mesh_start[i]; p < nl.mesh_start[i + 1]; ++p) {
      Vec3 f, t;
      mesh_entry_forces(p, i, contacts, scan, f, t);
      fi += f;
      ti += t;
    }
    force[bi] += fi;
    torque[bi] += ti;
  }
  flush();
  flush_walls();
}

double DemWorld::finish_chunk(std::size_t chunk, bool kick, bool drift_next) {
  auto& st = state_;
  const Vec3 g = model_.settings.gravity;
  const double drag = drag_rate_;
  const double half = 0.5 * model_.settings.time_step;
  const std::uint32_t b_begin = scratch_.chunk_body[chunk], b_end = scratch_.chunk_body[chunk + 1];
  // With frozen grains only the loaded bodies (the others' loads are zero and stay so).
  const bool listed = scratch_.frozen > 0;
  for (std::size_t u = 0; u < chunk; ++u) {
    // Earlier chunks' loads on this chunk's bodies, in chunk order.
    const std::uint32_t first = scratch_.chunk_body[u + 1];
    const std::uint32_t last = first + static_cast<std::uint32_t>(scratch_.spill_force[u].size());
    if (listed) {  // the loaded ones only: no other entry was written (force_chunk)
      for (std::uint32_t k = scratch_.chunk_loaded[chunk]; k < scratch_.chunk_loaded[chunk + 1]; ++k) {
        const std::uint32_t b = scratch_.loaded_bodies[k];
        if (b >= last) break;
        st.body_force[b] += scratch_.spill_force[u][b - first];
        st.body_torque[b] += scratch_.spill_torque[u][b - first];
      }
      continue;
    }
    for (std::uint32_t b = std::max(first, b_begin); b < std::min(last, b_end); ++b) {
      st.body_force[b] += scratch_.spill_force[u][b - first];
      st.body_torque[b] += scratch_.spill_torque[u][b - first];
    }
  }
  const std::uint32_t k_begin = listed ? scratch_.chunk_loaded[chunk] : b_begin;
  const std::uint32_t k_end = listed ? scratch_.chunk_loaded[chunk + 1] : b_end;
  if (drift_next && !scratch_.all_spheres) return finish_and_drift_clumps(b_begin, b_end, *scratch_.clump_blocks[chunk]);
  if (!listed && !(drag > 0)) {
    // The same operations as below, on the coordinates, so that the loop vectorises (the
    // divisions of the kick dominated it one grain at a time). Clumps' spins follow in blocks.
    double* const f = coordinates(st.body_force);
    double* const v = coordinates(st.body_v);
    double* const w = coordinates(st.body_w);
    const double* const t = coordinates(st.body_torque);
    const double* const inertia = coordinates(st.body_inertia);
    const double* const m = st.body_mass.data();
    const double gx = g.x(), gy = g.y(), gz = g.z();
    if (drift_next) {
      // The finish of this step (below) and the next step's first kick and drift (step()),
      // written as there, in one walk: the arrays are read and written once instead of twice.
      const double dt = model_.settings.time_step;
      double* const x = coordinates(st.body_x);
      double* const sx = coordinates(st.sphere_x);
      const double* const r = coordinates(st.neighbours.position_at_build);
      double moved2 = 0;
#pragma omp simd reduction(max : moved2)
      for (std::uint32_t b = b_begin; b < b_end; ++b) {
        const std::size_t c = 3 * static_cast<std::size_t>(b);
        const double mb = m[b];
        const double fx = f[c] + mb * gx, fy = f[c + 1] + mb * gy, fz = f[c + 2] + mb * gz;
        f[c] = fx, f[c + 1] = fy, f[c + 2] = fz;
        const double hm = half / mb;
        const double ux = v[c] + hm * fx, uy = v[c + 1] + hm * fy, uz = v[c + 2] + hm * fz;
        const double hi = half / inertia[c];
        const double sx0 = w[c] + hi * t[c], sy0 = w[c + 1] + hi * t[c + 1], sz0 = w[c + 2] + hi * t[c + 2];
        const double vx = ux + hm * fx, vy = uy + hm * fy, vz = uz + hm * fz;
        v[c] = vx, v[c + 1] = vy, v[c + 2] = vz;
        const double px = x[c] + dt * vx, py = x[c + 1] + dt * vy, pz = x[c + 2] + dt * vz;
        x[c] = px, x[c + 1] = py, x[c + 2] = pz;
        sx[c] = px, sx[c + 1] = py, sx[c + 2] = pz;
        w[c] = sx0 + hi * t[c], w[c + 1] = sy0 + hi * t[c + 1], w[c + 2] = sz0 + hi * t[c + 2];
        const double dx = px - r[c], dy = py - r[c + 1], dz = pz - r[c + 2];
        moved2 = std::max(moved2, dx * dx + dy * dy + dz * dz);
      }
      return moved2;
    }
    const bool spin = kick && scratch_.all_spheres;
    const bool linear = kick;
#pragma omp simd
    for (std::uint32_t b = b_begin; b < b_end; ++b) {
      const std::size_t c = 3 * static_cast<std::size_t>(b);
      const double mb = m[b];
      const double fx = f[c] + mb * gx, fy = f[c + 1] + mb * gy, fz = f[c + 2] + mb * gz;
      f[c] = fx, f[c + 1] = fy, f[c + 2] = fz;
      if (linear) {
        const double hm = half / mb;
        v[c] += hm * fx, v[c + 1] += hm * fy, v[c + 2] += hm * fz;
      }
      if (spin) {
        const double hi = half / inertia[c];
        w[c] += hi * t[c], w[c + 1] += hi * t[c + 1], w[c + 2] += hi * t[c + 2];
      }
    }
  } else {
    for (std::uint32_t k = k_begin; k < k_end; ++k) {
      const std::uint32_t b = listed ? scratch_.loaded_bodies[k] : k;
      if (listed && !scratch_.body_active[b]) {
        st.body_force[b].setZero();
        st.body_torque[b].setZero();
        continue;
      }
      st.body_force[b] += st.body_mass[b] * g;
      if (drag > 0) {
        st.body_force[b] -= (drag * st.body_mass[b]) * st.body_v[b];
        const Vec3 wb = st.body_q[b].conjugate() * st.body_w[b];
        st.body_torque[b] -= drag * (st.body_q[b] * Vec3(st.body_inertia[b].cwiseProduct(wb)));
      }
      if (kick) {
        if (scratch_.all_spheres) {
          second_kick(b);
        } else {
          st.body_v[b] += (half / st.body_mass[b]) * st.body_force[b];  // the spins in blocks below
        }
      }
    }
  }
  if (!kick || scratch_.all_spheres) return 0;
  // Clumps' angular velocities in vectorised blocks of the chunk's active bodies (a frozen
  // grain has no spin and no torque: nothing to kick).
  ClumpBlock& block = *scratch_.clump_blocks[chunk];
  std::uint32_t ids[kClumpBlock];
  std::uint32_t k = k_begin;
  while (k < k_end) {
    std::size_t n = 0;
    for (; k < k_end && n < kClumpBlock; ++k) {
      const std::uint32_t b = listed ? scratch_.loaded_bodies[k] : k;
      if (!listed || scratch_.body_active[b]) ids[n++] = b;
    }
    if (n == 0) break;
    load_clump_block(ids, n, block);
    kick_clumps(block, half);
    for (std::size_t k = 0; k < n; ++k) st.body_w[ids[k]] = Vec3(block.wx[k], block.wy[k], block.wz[k]);
  }
  return 0;
}

ForceScan DemWorld::merged_chunk_scans() const {
  ForceScan all;
  for (const ForceScan& s : scratch_.chunk_scan) {
    // Chunks cover ascending sphere ranges: the first deepest overlap and the first crowded
    // sphere are those of the lowest chunk, as in a serial scan.
    if (s.worst > all.worst) {
      all.worst = s.worst;
      all.worst_sphere = s.worst_sphere;
    }
    if (all.crowded < 0) all.crowded = s.crowded;
  }
  return all;
}

bool DemWorld::scan_stops(const ForceScan& scan) const {
  return scan.crowded >= 0 || scan.worst > model_.settings.max_overlap_ratio;
}

std::string DemWorld::scan_error(const ForceScan& scan) const {
  const auto& st = state_;
  if (scan.crowded >= 0) {
    const auto s = static_cast<std::size_t>(scan.crowded);
    return fmt::format("step {} (t = {:.6g} s): sphere id {} touches more than {} separate regions "
                       "of one mesh body (a mesh with many overlapping parts or a crushed grain)",
                       st.step, st.time, st.sphere_id[s], kMeshSlots);
  }
  if (scan.worst > model_.settings.max_overlap_ratio) {
    const auto s = static_cast<std::size_t>(scan.worst_sphere);
    const Vec3 x = st.sphere_x[s];
    return fmt::format(
        "step {} (t = {:.6g} s): overlap of {:.3g} R* at sphere id {} (body id {}) at ({:.6g}, {:.6g}, {:.6g}) m "
        "exceeds the bound {:.3g} R*: the time step is too large for the impact speeds, or grains were "
        "inserted overlapping",
        st.step, st.time, scan.worst, st.sphere_id[s], st.body_id[st.sphere_body[s]], x.x(), x.y(), x.z(),
        model_.settings.max_overlap_ratio);
  }
  return {};
}

void DemWorld::check_scan(const ForceScan& scan) const { stop_on(scan_error(scan)); }

bool DemWorld::can_drift_ahead() const {
  // The drift's and the finish's plain walks (step(), finish_chunk and finish_and_drift_clumps):
  // none frozen, no drag.
  return scratch_.frozen == 0 && !(drag_rate_ > 0) && model_.settings.kernel != ForceKernel::reference;
}

void DemWorld::compute_forces(bool kick, bool drift_next) {
  auto& st = state_;
  if (!model_.mesh_bodies.empty()) {
    scratch_.mesh_kin.resize(model_.mesh_bodies.size());
    for (std::size_t b = 0; b < scratch_.mesh_kin.size(); ++b) scratch_.mesh_kin[b] = mesh_body_kinematics(b, st.time);
  }
  const int team = team_size();
  if (model_.settings.kernel == ForceKernel::reference) {
    compute_forces_reference();
    if (kick) {
      const long nb = static_cast<long>(st.body_count());
#pragma omp parallel for num_threads(team) if (team > 1) schedule(static)
      for (long b = 0; b < nb; ++b) second_kick(static_cast<std::uint32_t>(b));
    }
    if (!model_.mesh_bodies.empty()) accumulate_body_loads();
    return;
  }
  const std::size_t chunks = scratch_.chunk_body.size() - 1;
  const bool spheres = scratch_.all_spheres;
  const bool prefetch = prefetch_partners();
  if (!scratch_.body_pair_start.empty()) {
    // The body pairs' held bits are read again once a pass has gone through the sphere rows.
    if (scratch_.frozen > 0) scratch_.body_pairs_held = false;
    else if (!scratch_.body_pairs_held) refresh_body_pair_held();
  }
  using Clock = std::chrono::steady_clock;
  const auto forces_started = Clock::now();
  if (phase_seconds_.chunk_forces.size() < chunks) phase_seconds_.chunk_forces.resize(chunks, 0.0);
  auto run_chunk = [&](std::size_t c) {
    const auto chunk_started = Clock::now();
    scratch_.chunk_scan[c] = ForceScan{};
    auto& contacts = scratch_.chunk_contacts[c];
    auto& scan = scratch_.chunk_scan[c];
    with_contact_model(model_.settings.rolling, model_.settings.cohesion, [&]<class Rolling, class Cohesion>() {
      if (prefetch) {
        if (spheres) force_chunk<true, Rolling, Cohesion, true>(c, contacts, scan);
        else force_chunk<false, Rolling, Cohesion, true>(c, contacts, scan);
      } else {
        if (spheres) force_chunk<true, Rolling, Cohesion, false>(c, contacts, scan);
        else force_chunk<false, Rolling, Cohesion, false>(c, contacts, scan);
      }
    });
    phase_seconds_.chunk_forces[c] += seconds_since(chunk_started);
  };
  Clock::time_point finish_started;
  drift_next = drift_next && kick && can_drift_ahead();
  // A step that will stop on its scan (check_scan) does not drift ahead: the state it stops
  // with is the finished one, as without drift_next.
  auto scan_passes = [&]() { return !scan_stops(merged_chunk_scans()); };
  double moved2 = 0;
  bool drifted = false;
  if (team == 1) {
    for (std::size_t c = 0; c < chunks; ++c) run_chunk(c);
    finish_started = Clock::now();
    drifted = drift_next && scan_passes();
    for (std::size_t c = 0; c < chunks; ++c) moved2 = std::max(moved2, finish_chunk(c, kick, drifted));
  } else {
#pragma omp parallel num_threads(team) reduction(max : moved2)
    {
      // Chunks are fixed by the settings; which thread runs one does not change its sums. Each
      // thread takes a contiguous run of chunks (the bodies it drifted, about).
      const auto nt = static_cast<std::size_t>(omp_get_num_threads());
      const auto t = static_cast<std::size_t>(omp_get_thread_num());
      const std::size_t c_first = chunks * t / nt, c_last = chunks * (t + 1) / nt;
      for (std::size_t c = c_first; c < c_last; ++c) run_chunk(c);
#pragma omp barrier
#pragma omp master
      finish_started = Clock::now();
      const bool drift = drift_next && scan_passes();  // the same answer on every thread
#pragma omp master
      drifted = drift;
      for (std::size_t c = c_first; c < c_last; ++c) moved2 = std::max(moved2, finish_chunk(c, kick, drift));
    }
  }
  if (drifted) {
    drifted_ahead_ = true;
    moved2_ahead_ = moved2;
    ++drifts_ahead_;
  }
  phase_seconds_.forces += std::chrono::duration<double>(finish_started - forces_started).count();
  phase_seconds_.finish += seconds_since(finish_started);
  const ForceScan all = merged_chunk_scans();
  check_scan(all);
  scratch_.max_overlap_seen = all.worst;
  scratch_.max_overlap_sphere = all.worst_sphere < 0 ? 0 : static_cast<std::uint32_t>(all.worst_sphere);
  if (!model_.mesh_bodies.empty()) accumulate_body_loads();
}

}  // namespace helica
