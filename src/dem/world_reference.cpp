// The DemWorld's reference force kernel: the scalar contact law per pair into per-pair buffers,
// then a gather per sphere; slow and plain, the fast pass is tested against it.
#include "dem/world.hpp"

#include <cmath>

namespace helica {

void DemWorld::compute_forces_reference() {
  const int team = team_size();
  auto& st = state_;
  auto& nl = st.neighbours;
  const double dt = model_.settings.time_step;
  const RollingModel rolling = model_.settings.rolling;
  const long ns = static_cast<long>(st.sphere_count());
  ForceScan all;

  // Sphere-sphere contacts: each pair writes its own slots, so threads never collide and the
  // later gather sums in a fixed order (bit-identical for any thread count).
#pragma omp parallel num_threads(team) if (team > 1)
  {
    ForceScan scan;  // this thread's
    std::vector<MeshContact> contacts;
#pragma omp for schedule(static) nowait
    for (long i = 0; i < ns; ++i) {
      const Vec3 xi = st.sphere_x[i];
      const double ri = st.sphere_radius[i];
      const std::uint32_t bi = st.sphere_body[i];
      const int mi = st.sphere_material[i];
      const bool i_frozen = scratch_.frozen > 0 && !scratch_.sphere_active[i];
      for (std::uint32_t p = nl.pair_start[i]; p < nl.pair_start[i + 1]; ++p) {
        const std::uint32_t j = nl.pair_j[p];
        if (i_frozen && !scratch_.sphere_active[j]) {
          // Neither moves: the contact keeps its history and acts on nothing.
          scratch_.pair_force[p].setZero();
          scratch_.pair_torque_i[p].setZero();
          scratch_.pair_torque_j[p].setZero();
          continue;
        }
        const Vec3 d = st.sphere_x[j] - xi;
        const double rsum = ri + st.sphere_radius[j];
        const double dist2 = d.squaredNorm();
        if (dist2 >= rsum * rsum) {
          nl.pair_history[p].tangential.setZero();
          scratch_.pair_force[p].setZero();
          scratch_.pair_torque_i[p].setZero();
          scratch_.pair_torque_j[p].setZero();
          continue;
        }
        const double dist = std::sqrt(dist2);
        const std::uint32_t bj = st.sphere_body[j];
        ContactKinematics k;
        k.overlap = rsum - dist;
        k.normal = d / dist;
        const Vec3 c = xi + (ri - 0.5 * k.overlap) * k.normal;
        const Vec3 li = c - st.body_x[bi], lj = c - st.body_x[bj];
        k.v_rel = (st.body_v[bi] + st.body_w[bi].cross(li)) - (st.body_v[bj] + st.body_w[bj].cross(lj));
        k.w_rel = st.body_w[bi] - st.body_w[bj];
        k.r_eff = ri * st.sphere_radius[j] / rsum;
        const double mbi = st.body_mass[bi], mbj = st.body_mass[bj];
        k.m_eff = mbi * mbj / (mbi + mbj);
        k.lever_i = li.norm();
        k.lever_j = lj.norm();
        k.inv_inertia_i = 1.0 / st.body_inertia[bi].minCoeff();
        k.inv_inertia_j = 1.0 / st.body_inertia[bj].minCoeff();
        k.dt = dt;
        scan.note(k.overlap, k.r_eff, i);
        const PairParams& pp = model_.pair(mi, st.sphere_material[j]);
        k.radius_i = ri;
        k.radius_j = st.sphere_radius[j];
        const ContactResult r = contact_forces(rolling, model_.settings.cohesion, pp, k, nl.pair_history[p]);
        scratch_.pair_force[p] = r.force_on_i;
        scratch_.pair_torque_i[p] = li.cross(r.force_on_i) + k.lever_i * r.rolling_on_i;
        scratch_.pair_torque_j[p] = -lj.cross(r.force_on_i) - k.lever_j * r.rolling_on_i;
      }
      // Walls touching sphere i.
      for (std::uint32_t p = nl.wall_start[i]; p < nl.wall_start[i + 1]; ++p) {
        if (i_frozen) {
          scratch_.wall_force[p].setZero();
          scratch_.wall_torque[p].setZero();
          continue;
        }
        wall_entry_forces(p, static_cast<std::uint32_t>(i), scan, scratch_.wall_force[p], scratch_.wall_torque[p]);
      }
      for (std::uint32_t p = nl.mesh_start[i]; p < nl.mesh_start[i + 1]; ++p) {
        mesh_entry_forces(p, static_cast<std::uint32_t>(i), contacts, scan, scratch_.mesh_force[p], scratch_.mesh_torque[p]);
      }
    }
#pragma omp critical
    {
      // Ties and the crowded sphere go to the lowest sphere index, whatever thread saw them.
      if (scan.crowded >= 0 && (all.crowded < 0 || scan.crowded < all.crowded)) all.crowded = scan.crowded;
      if (scan.worst > all.worst ||
          (scan.worst == all.worst && scan.worst_sphere >= 0 && scan.worst_sphere < all.worst_sphere)) {
        all.worst = scan.worst;
        all.worst_sphere = scan.worst_sphere;
      }
    }
  }
  check_scan(all);
  scratch_.max_overlap_seen = all.worst;
  scratch_.max_overlap_sphere = all.worst_sphere < 0 ? 0 : static_cast<std::uint32_t>(all.worst_sphere);

  // Gather per sphere in a fixed order, then per body with gravity.
#pragma omp parallel for num_threads(team) if (team > 1) schedule(static)
  for (long s = 0; s < ns; ++s) {
    Vec3 f = Vec3::Zero(), t = Vec3::Zero();
    for (std::uint32_t p = nl.pair_start[s]; p < nl.pair_start[s + 1]; ++p) {
      f += scratch_.pair_force[p];
      t += scratch_.pair_torque_i[p];
    }
    for (std::uint32_t k = scratch_.rev_start[s]; k < scratch_.rev_start[s + 1]; ++k) {
      const std::uint32_t p = scratch_.rev_pair[k];
      f -= scratch_.pair_force[p];
      t += scratch_.pair_torque_j[p];
    }
    for (std::uint32_t p = nl.wall_start[s]; p < nl.wall_start[s + 1]; ++p) {
      f += scratch_.wall_force[p];
      t += scratch_.wall_torque[p];
    }
    for (std::uint32_t p = nl.mesh_start[s]; p < nl.mesh_start[s + 1]; ++p) {
      f += scratch_.mesh_force[p];
      t += scratch_.mesh_torque[p];
    }
    scratch_.sphere_force[s] = f;
    scratch_.sphere_torque[s] = t;
  }
  const Vec3 g = model_.settings.gravity;
  const double drag = drag_rate_;
  const long nb = static_cast<long>(st.body_count());
#pragma omp parallel for num_threads(team) if (team > 1) schedule(static)
  for (long b = 0; b < nb; ++b) {
    if (scratch_.frozen > 0 && !scratch_.body_active[b]) {
      st.body_force[b].setZero();
      st.body_torque[b].setZero();
      continue;
    }
    Vec3 f = st.body_mass[b] * g, t = Vec3::Zero();
    const std::uint32_t first = st.body_first_sphere[b];
    for (std::uint32_t k = 0; k < st.body_sphere_count[b]; ++k) {
      f += scratch_.sphere_force[first + k];
      t += scratch_.sphere_torque[first + k];
    }
    if (drag > 0) {
      f -= (drag * st.body_mass[b]) * st.body_v[b];
      const Vec3 wb = st.body_q[b].conjugate() * st.body_w[b];
      t -= drag * (st.body_q[b] * Vec3(st.body_inertia[b].cwiseProduct(wb)));
    }
    st.body_force[b] = f;
    st.body_torque[b] = t;
  }
}

}  // namespace helica
