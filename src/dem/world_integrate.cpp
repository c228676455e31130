// The DemWorld's velocity Verlet integrator: the half kicks and drift of one-sphere grains and of
// rigid clumps in blocks (orientations by the vectorised rotation of clump_rotation.hpp).
#include "dem/world.hpp"

#include <algorithm>
#include <omp.h>

#include "dem/clump_rotation.hpp"

namespace helica {

namespace {

// R I^-1 R^T v for a body with principal moments `inertia` and rotation r.
Vec3 apply_inverse_inertia(const Mat3& r, const Vec3& inertia, const Vec3& v) {
  return r * (r.transpose() * v).cwiseQuotient(inertia);
}

}  // namespace

double DemWorld::finish_and_drift_clumps(std::uint32_t b_begin, std::uint32_t b_end, ClumpBlock& block) {
  // The finish (gravity, the second half kicks) and the next step's first kick and drift, with
  // the operations of finish_chunk, kick_clumps and drift_clumps in their order (the same bits
  // as step by step): the linear part in one walk over the chunk, then the spins in blocks
  // loaded once for both half kicks and the rotation (kick_and_rotate_clumps), the spheres
  // placed as each block is done. Bisphere bed: finish and drift 0.45 s against 0.66 s per 500
  // steps on 1 thread, 0.28 s against 0.38 on 2.
  auto& st = state_;
  const Vec3 g = model_.settings.gravity;
  const double dt = model_.settings.time_step;
  const double half = 0.5 * dt;
  const double gx = g.x(), gy = g.y(), gz = g.z();
  double* const f = coordinates(st.body_force);
  double* const v = coordinates(st.body_v);
  double* const x = coordinates(st.body_x);
  const double* const m = st.body_mass.data();
  std::uint32_t ids[kClumpBlock];
#pragma omp simd
  for (std::uint32_t b = b_begin; b < b_end; ++b) {
    const std::size_t c = 3 * static_cast<std::size_t>(b);
    const double mb = m[b];
    const double fx = f[c] + mb * gx, fy = f[c + 1] + mb * gy, fz = f[c + 2] + mb * gz;
    f[c] = fx, f[c + 1] = fy, f[c + 2] = fz;
    const double hm = half / mb;
    const double ux = v[c] + hm * fx, uy = v[c + 1] + hm * fy, uz = v[c + 2] + hm * fz;
    const double vx = ux + hm * fx, vy = uy + hm * fy, vz = uz + hm * fz;
    v[c] = vx, v[c + 1] = vy, v[c + 2] = vz;
    x[c] += dt * vx, x[c + 1] += dt * vy, x[c + 2] += dt * vz;
  }
  double moved2 = 0;
  for (std::uint32_t b0 = b_begin; b0 < b_end; b0 += static_cast<std::uint32_t>(kClumpBlock)) {
    const auto n = static_cast<std::size_t>(std::min<std::uint32_t>(b_end - b0, kClumpBlock));
    for (std::size_t k = 0; k < n; ++k) ids[k] = b0 + static_cast<std::uint32_t>(k);
    load_clump_block(ids, n, block);
    kick_and_rotate_clumps(block, dt);
    for (std::size_t k = 0; k < n; ++k) {
      // The finished spin, from which rotate_clump starts where the block's series does not hold.
      const std::uint32_t b = ids[k];
      if (block.large[k]) kick_clump(st.body_q[b], st.body_w[b], st.body_torque[b], st.body_inertia[b], half);
    }
    moved2 = std::max(moved2, place_clumps(ids, n, block));
  }
  return moved2;
}

double DemWorld::drift_grains() {
  const int team = team_size();
  auto& st = state_;
  const long nb = static_cast<long>(st.body_count());
  const Vec3* const ref = st.neighbours.position_at_build.data();
  const bool any_frozen = scratch_.frozen > 0;
  double moved2 = 0;
  if (drifted_ahead_) {
    // Done by the last step's finish (step(true)).
    moved2 = moved2_ahead_;
    drifted_ahead_ = false;
  } else if (scratch_.all_spheres && !any_frozen) {
    // The same operations as first_kick_and_drift, on the coordinates, so that the loop
    // vectorises (the two divisions per grain dominated it one grain at a time).
    const double dt = model_.settings.time_step;
    const double half = 0.5 * dt;
    double* const x = coordinates(st.body_x);
    double* const v = coordinates(st.body_v);
    double* const w = coordinates(st.body_w);
    double* const sx = coordinates(st.sphere_x);
    const double* const f = coordinates(st.body_force);
    const double* const t = coordinates(st.body_torque);
    const double* const inertia = coordinates(st.body_inertia);
    const double* const m = st.body_mass.data();
    const double* const r = coordinates(st.neighbours.position_at_build);
#pragma omp parallel for num_threads(team) if (team > 1) schedule(static) reduction(max : moved2)
    for (long b = 0; b < nb; ++b) {
      const long c = 3 * b;
      const double hm = half / m[b];
      const double vx = v[c] + hm * f[c], vy = v[c + 1] + hm * f[c + 1], vz = v[c + 2] + hm * f[c + 2];
      v[c] = vx, v[c + 1] = vy, v[c + 2] = vz;
      const double px = x[c] + dt * vx, py = x[c + 1] + dt * vy, pz = x[c + 2] + dt * vz;
      x[c] = px, x[c + 1] = py, x[c + 2] = pz;
      sx[c] = px, sx[c + 1] = py, sx[c + 2] = pz;
      const double hi = half / inertia[c];
      w[c] += hi * t[c], w[c + 1] += hi * t[c + 1], w[c + 2] += hi * t[c + 2];
      const double dx = px - r[c], dy = py - r[c + 1], dz = pz - r[c + 2];
      moved2 = std::max(moved2, dx * dx + dy * dy + dz * dz);
    }
  } else if (scratch_.all_spheres) {
#pragma omp parallel for num_threads(team) if (team > 1) schedule(static) reduction(max : moved2)
    for (long b = 0; b < nb; ++b) {
      // A frozen grain has no velocity and no load: the drift would leave it, and its sphere,
      // exactly where it was frozen (at its build position).
      if (any_frozen && !scratch_.body_active[b]) continue;
      first_kick_and_drift(static_cast<std::uint32_t>(b));
      st.sphere_x[b] = st.body_x[b];
      moved2 = std::max(moved2, (st.body_x[b] - ref[b]).squaredNorm());
    }
  } else {
    // Clumps in blocks, whose rotations are evaluated together (vectorised). With frozen
    // grains the blocks are made of the active ones only: a frozen grain stays where it was
    // frozen (its rotation would only renormalise its orientation).
    const long na = any_frozen ? static_cast<long>(scratch_.active_bodies.size()) : nb;
    const long blocks = (na + static_cast<long>(kClumpBlock) - 1) / static_cast<long>(kClumpBlock);
    scratch_.reserve_clump_blocks(static_cast<std::size_t>(team));
#pragma omp parallel num_threads(team) if (team > 1) reduction(max : moved2)
    {
      ClumpBlock& block = *scratch_.clump_blocks[static_cast<std::size_t>(omp_get_thread_num())];
      std::uint32_t ids[kClumpBlock];
#pragma omp for schedule(static)
      for (long k = 0; k < blocks; ++k) {
        const long first = k * static_cast<long>(kClumpBlock);
        const auto n = static_cast<std::size_t>(std::min(na - first, static_cast<long>(kClumpBlock)));
        const std::uint32_t* bodies = ids;
        if (any_frozen) {
          bodies = scratch_.active_bodies.data() + first;
        } else {
          for (std::size_t u = 0; u < n; ++u) ids[u] = static_cast<std::uint32_t>(first) + static_cast<std::uint32_t>(u);
        }
        moved2 = std::max(moved2, drift_clumps(bodies, n, block));
      }
    }
  }
  return moved2;
}

void DemWorld::first_kick_and_drift(std::uint32_t b) {
  auto& st = state_;
  const double dt = model_.settings.time_step;
  const double half = 0.5 * dt;
  st.body_v[b] += (half / st.body_mass[b]) * st.body_force[b];
  st.body_x[b] += dt * st.body_v[b];
  st.body_w[b] += (half / st.body_inertia[b].x()) * st.body_torque[b];
}

void DemWorld::load_clump_block(const std::uint32_t* bodies, std::size_t n, ClumpBlock& block) const {
  const auto& st = state_;
  block.size = n;
  if (n > 0 && bodies[n - 1] - bodies[0] == n - 1) {
    // Consecutive bodies (every list passed here ascends): strided copies of the coordinates,
    // which vectorise. Eigen stores a quaternion as x, y, z, w.
    const std::size_t b0 = bodies[0];
    const double* const q = st.body_q.data()->coeffs().data() + 4 * b0;
    const double* const w = coordinates(st.body_w) + 3 * b0;
    const double* const t = coordinates(st.body_torque) + 3 * b0;
    const double* const in = coordinates(st.body_inertia) + 3 * b0;
#pragma omp simd
    for (std::size_t k = 0; k < n; ++k) {
      block.qw[k] = q[4 * k + 3], block.qx[k] = q[4 * k], block.qy[k] = q[4 * k + 1], block.qz[k] = q[4 * k + 2];
      block.wx[k] = w[3 * k], block.wy[k] = w[3 * k + 1], block.wz[k] = w[3 * k + 2];
      block.tx[k] = t[3 * k], block.ty[k] = t[3 * k + 1], block.tz[k] = t[3 * k + 2];
      block.ix[k] = in[3 * k], block.iy[k] = in[3 * k + 1], block.iz[k] = in[3 * k + 2];
    }
    return;
  }
  for (std::size_t k = 0; k < n; ++k) {
    const std::uint32_t b = bodies[k];
    const Quat& q = st.body_q[b];
    block.qw[k] = q.w(), block.qx[k] = q.x(), block.qy[k] = q.y(), block.qz[k] = q.z();
    const Vec3& w = st.body_w[b];
    block.wx[k] = w.x(), block.wy[k] = w.y(), block.wz[k] = w.z();
    const Vec3& t = st.body_torque[b];
    block.tx[k] = t.x(), block.ty[k] = t.y(), block.tz[k] = t.z();
    const Vec3& i = st.body_inertia[b];
    block.ix[k] = i.x(), block.iy[k] = i.y(), block.iz[k] = i.z();
  }
}

double DemWorld::drift_clumps(const std::uint32_t* bodies, std::size_t n, ClumpBlock& block) {
  auto& st = state_;
  const double dt = model_.settings.time_step;
  const double half = 0.5 * dt;
  for (std::size_t k = 0; k < n; ++k) {
    const std::uint32_t b = bodies[k];
    st.body_v[b] += (half / st.body_mass[b]) * st.body_force[b];
    st.body_x[b] += dt * st.body_v[b];
  }
  load_clump_block(bodies, n, block);
  rotate_clumps(block, dt);
  return place_clumps(bodies, n, block);
}

double DemWorld::place_clumps(const std::uint32_t* bodies, std::size_t n, ClumpBlock& block) {
  auto& st = state_;
  const double dt = model_.settings.time_step;
  const Vec3* const ref = st.neighbours.position_at_build.data();
  double moved2 = 0;
  // One body at a time: walks over the block's spheres vectorised with their bodies' rotations
  // gathered or laid out per sphere were slower.
  for (std::size_t k = 0; k < n; ++k) {
    const std::uint32_t b = bodies[k];
    double r[9];
    if (block.large[k]) {
      Mat3 r1;
      rotate_clump(st.body_q[b], st.body_w[b], st.body_torque[b], st.body_inertia[b], dt, r1);
      for (int e = 0; e < 9; ++e) r[e] = r1(e / 3, e % 3);
    } else {
      st.body_q[b] = Quat(block.qw[k], block.qx[k], block.qy[k], block.qz[k]);
      st.body_w[b] = Vec3(block.wx[k], block.wy[k], block.wz[k]);
      for (int e = 0; e < 9; ++e) r[e] = block.r[e][k];
    }
    // Scalars read in place: a Vec3 copy went through the stack.
    const double xx = st.body_x[b].x(), xy = st.body_x[b].y(), xz = st.body_x[b].z();
    const std::uint32_t first = st.body_first_sphere[b];
    for (std::uint32_t s = first; s < first + st.body_sphere_count[b]; ++s) {
      const Vec3& o = st.sphere_offset[s];
      st.sphere_x[s] = Vec3(xx + (r[0] * o.x() + r[1] * o.y() + r[2] * o.z()),
                            xy + (r[3] * o.x() + r[4] * o.y() + r[5] * o.z()),
                            xz + (r[6] * o.x() + r[7] * o.y() + r[8] * o.z()));
      moved2 = std::max(moved2, (st.sphere_x[s] - ref[s]).squaredNorm());
    }
  }
  return moved2;
}

void DemWorld::second_kick(std::uint32_t b) {
  auto& st = state_;
  const double half = 0.5 * model_.settings.time_step;
  st.body_v[b] += (half / st.body_mass[b]) * st.body_force[b];
  if (scratch_.all_spheres) {
    st.body_w[b] += (half / st.body_inertia[b].x()) * st.body_torque[b];
    return;
  }
  // Linear in L: w += R I^-1 R^T (T dt/2).
  st.body_w[b] += apply_inverse_inertia(st.body_q[b].toRotationMatrix(), st.body_inertia[b], half * st.body_torque[b]);
}

}  // namespace helica
