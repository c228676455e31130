// The DemWorld's active region: which grains lie beyond every mesh body's reach and rest, and so
// are frozen (no drift, no loads) until a body comes near or they move.
#include "dem/world.hpp"

namespace helica {

std::size_t DemWorld::classify_bodies(std::span<const Vec3> x, const std::vector<BodyKinematics>& kin,
                                      std::vector<std::uint8_t>& body_active) const {
  const auto& st = state_;
  const std::size_t nb = st.body_count();
  body_active.assign(nb, 1);
  const double reach = model_.settings.active_distance;
  if (!(reach > 0) || model_.mesh_bodies.empty() || x.size() != st.sphere_count() ||
      kin.size() != model_.mesh_bodies.size()) {
    return 0;
  }
  std::vector<Vec3> centre(model_.mesh_bodies.size());
  for (std::size_t m = 0; m < centre.size(); ++m) {
    centre[m] = kin[m].pose().to_world(model_.mesh_bodies[m].bound_centre);
  }
  // Every grain at every rebuild, on the team.
  // Grains still moving at the last full rebuild stay active (flags made there, so that a
  // mesh-only rebuild and a restart judge them alike).
  const std::vector<std::uint8_t>& moving = st.neighbours.moving_at_build;
  const bool by_speed = moving.size() == nb;
  long frozen = 0;
  const long nbl = static_cast<long>(nb);
  const int team = team_size();
#pragma omp parallel for num_threads(team) if (team > 1) schedule(static) reduction(+ : frozen)
  for (long b = 0; b < nbl; ++b) {
    const Vec3& xb = x[st.body_first_sphere[b]];
    bool near = false;
    for (std::size_t m = 0; m < centre.size() && !near; ++m) {
      const double limit = model_.mesh_bodies[m].bound_radius + reach;
      near = (xb - centre[m]).squaredNorm() <= limit * limit;
    }
    if (near || (by_speed && moving[b])) continue;
    body_active[b] = 0;
    ++frozen;
  }
  return static_cast<std::size_t>(frozen);
}

std::size_t DemWorld::classify_active() {
  const auto& st = state_;
  const auto& nl = st.neighbours;
  scratch_.frozen = classify_bodies(nl.position_at_build, nl.mesh_kinematics_at_build, scratch_.body_active);
  scratch_.sphere_active.assign(st.sphere_count(), 1);
  if (scratch_.frozen == 0) return 0;
  const long nbl = static_cast<long>(st.body_count());
  const int team = team_size();
#pragma omp parallel for num_threads(team) if (team > 1) schedule(static)
  for (long b = 0; b < nbl; ++b) {
    if (scratch_.body_active[b]) continue;
    for (std::uint32_t k = 0; k < st.body_sphere_count[b]; ++k) scratch_.sphere_active[st.body_first_sphere[b] + k] = 0;
  }
  return scratch_.frozen;
}

void DemWorld::mark_moving_grains() {
  auto& st = state_;
  auto& moving = st.neighbours.moving_at_build;
  const double rest_speed = model_.settings.active_rest_speed;
  if (!(rest_speed > 0) || !(model_.settings.active_distance > 0) || model_.mesh_bodies.empty()) {
    std::vector<std::uint8_t>().swap(moving);
    return;
  }
  const long nbl = static_cast<long>(st.body_count());
  moving.assign(st.body_count(), 0);
  const int team = team_size();
#pragma omp parallel for num_threads(team) if (team > 1) schedule(static)
  for (long b = 0; b < nbl; ++b) {
    const double r = st.sphere_radius[st.body_first_sphere[b]];
    moving[b] = st.body_v[b].norm() + st.body_w[b].norm() * r > rest_speed ? 1 : 0;
  }
}

void DemWorld::freeze_inactive() {
  // Grains leaving the active region stop where they are (their little remaining motion is
  // what the active distance must be large enough to make negligible).
  if (classify_active() == 0) return;
  stop_frozen(true);
}

void DemWorld::stop_frozen(bool velocities) {
  // Loads too: the force pass leaves a frozen grain's alone unless a neighbour loads it.
  auto& st = state_;
  if (scratch_.frozen == 0) return;
  const bool loads = st.body_force.size() == st.body_count() && st.body_torque.size() == st.body_count();
  for (std::size_t b = 0; b < scratch_.body_active.size(); ++b) {
    if (scratch_.body_active[b]) continue;
    if (velocities) {
      st.body_v[b].setZero();
      st.body_w[b].setZero();
    }
    if (loads) {
      st.body_force[b].setZero();
      st.body_torque[b].setZero();
    }
  }
}

}  // namespace helica
