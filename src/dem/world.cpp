// The DemWorld's lifecycle: construction and the model's checks, the state set, grains added and
// removed, co-simulated poses, the step that ties the passes together, and the statistics.
#include "dem/world.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <stdexcept>

#include <fmt/format.h>

#include "core/error.hpp"
#include "core/wall_clock.hpp"

namespace helica {

DemWorld::DemWorld(DemModel model) : model_(std::move(model)), drag_rate_(model_.settings.drag_rate) {
  const auto& s = model_.settings;
  if (!(s.time_step > 0)) throw Error("DEM time step must be > 0");
  if (!(s.skin > 0)) throw Error("DEM neighbour skin must be > 0");
  if (s.threads < 1) throw Error("DEM thread count must be >= 1");
  if (model_.walls.size() > 65535) throw Error("too many walls");
  if (model_.mesh_bodies.size() > 65535) throw Error("too many mesh bodies");
  for (const auto& b : model_.mesh_bodies) {
    if (!b.collider) throw Error(fmt::format("mesh body '{}' has no mesh", b.name));
    if (b.material < 0 || b.material >= static_cast<int>(model_.materials.size())) {
      throw Error(fmt::format("mesh body '{}': unknown material index {}", b.name, b.material));
    }
    if (!(b.bound_radius > 0) || !b.bound_centre.allFinite()) {
      throw Error(fmt::format("mesh body '{}' has no bounding sphere (build it with make_mesh_body)", b.name));
    }
    if (!(b.bound_half_length.minCoeff() >= 0) || !(b.bound_axis_radius.minCoeff() >= 0) ||
        !((b.bound_half_length.cwiseProduct(b.bound_half_length) + b.bound_axis_radius.cwiseProduct(b.bound_axis_radius))
              .minCoeff() >= b.bound_radius * b.bound_radius * (1 - 1e-9))) {
      // Each cylinder holds the farthest vertex, so h^2 + r^2 >= R^2: zero cylinders were never set.
      throw Error(fmt::format("mesh body '{}' has no bounding cylinders (build it with make_mesh_body)", b.name));
    }
    body_loads_.push_back(MeshBodyLoads{});
    body_loads_.back().loads = BodyLoadAccumulator(b.slices);
    body_loads_.back().kinematics = evaluate_motion(b.motion, b.initial_pose, -b.motion_start);
    body_loads_.back().loads.reset(body_loads_.back().kinematics.pose());
  }
  refresh_mesh_speed_bounds();
  init_coupled_state();
}

void DemWorld::refresh_mesh_speed_bounds() {
  // Fixed by the model and the largest grain radius: made again only when that changes, not
  // at every step's trigger check.
  const double reach = scratch_.max_radius + model_.settings.skin;
  scratch_.mesh_speed_bound.clear();
  for (const MeshBodySpec& b : model_.mesh_bodies) {
    scratch_.mesh_speed_bound.push_back(b.motion.velocity.norm() +
                                std::abs(b.motion.omega()) * mesh_spin_radius(b, b.initial_pose, reach));
  }
}

void DemWorld::init_coupled_state() {
  auto& st = state_;
  const std::size_t nm = model_.mesh_bodies.size();
  if (st.coupled_kinematics.size() != nm || st.coupled_time.size() != nm) {
    // A state made without these bodies (a bed): coupled bodies start at rest at their pose.
    st.coupled_kinematics.assign(nm, BodyKinematics{});
    st.coupled_time.assign(nm, st.time);
    for (std::size_t b = 0; b < nm; ++b) {
      st.coupled_kinematics[b].position = model_.mesh_bodies[b].initial_pose.position;
      st.coupled_kinematics[b].orientation = model_.mesh_bodies[b].initial_pose.orientation;
    }
  }
}

void DemWorld::set_mesh_body_kinematics(std::size_t b, const BodyKinematics& kinematics) {
  if (b >= model_.mesh_bodies.size() || !model_.mesh_bodies[b].coupled) {
    throw Error(fmt::format("set_mesh_body_kinematics: mesh body {} is not a co-simulated body", b));
  }
  if (!kinematics.position.allFinite() || !kinematics.velocity.allFinite() ||
      !kinematics.angular_velocity.allFinite() || !kinematics.orientation.coeffs().allFinite()) {
    throw SimulationError(fmt::format("mesh body '{}' received a non-finite pose or velocity from the multibody side at t = {:.6g} s",
                                      model_.mesh_bodies[b].name, state_.time));
  }
  state_.coupled_kinematics[b] = kinematics;
  state_.coupled_kinematics[b].orientation.normalize();
  state_.coupled_time[b] = state_.time;
}

BodyKinematics DemWorld::mesh_body_kinematics(std::size_t b, double t) const {
  const MeshBodySpec& m = model_.mesh_bodies.at(b);
  if (m.coupled) return extrapolate_kinematics(state_.coupled_kinematics[b], t - state_.coupled_time[b]);
  return evaluate_motion(m.motion, m.initial_pose, t - m.motion_start);
}

void DemWorld::set_state(DemState state) {
  require_finished_state("set_state");
  state_ = std::move(state);
  adopt_bodies();
  if (state_.neighbours.valid) {
    if (state_.neighbours.pair_start.size() != state_.sphere_count() + 1 ||
        state_.neighbours.wall_start.size() != state_.sphere_count() + 1 ||
        state_.neighbours.position_at_build.size() != state_.sphere_count()) {
      throw Error("set_state: neighbour list does not match the particle arrays");
    }
    for (std::uint16_t w : state_.neighbours.wall_index) {
      if (w >= model_.walls.size()) throw Error("set_state: neighbour list refers to a wall this model lacks");
    }
    auto& nl = state_.neighbours;
    if (nl.mesh_start.empty() && nl.mesh_body.empty()) nl.mesh_start.assign(state_.sphere_count() + 1, 0);
    if (nl.mesh_start.size() != state_.sphere_count() + 1 || nl.mesh_start.back() != nl.mesh_body.size() ||
        nl.mesh_slots.size() != nl.mesh_body.size() * kMeshSlots) {
      throw Error("set_state: mesh contact list does not match the particle arrays");
    }
    for (std::uint16_t b : nl.mesh_body) {
      if (b >= model_.mesh_bodies.size()) throw Error("set_state: mesh contact list refers to a body this model lacks");
    }
    if (nl.mesh_kinematics_at_build.size() != model_.mesh_bodies.size()) {
      // Older checkpoints (version 2) had prescribed bodies only, whose poses follow from the time.
      for (const auto& mb : model_.mesh_bodies) {
        if (mb.coupled && !nl.mesh_body.empty()) throw Error("set_state: checkpoint lacks the poses of co-simulated bodies");
      }
      nl.mesh_kinematics_at_build.resize(model_.mesh_bodies.size());
      for (std::size_t b = 0; b < model_.mesh_bodies.size(); ++b) {
        nl.mesh_kinematics_at_build[b] = mesh_body_kinematics(b, nl.mesh_build_time);
      }
    }
    classify_active();  // before the scratch: the force chunks weigh frozen grains by it
    stop_frozen(false);  // their loads are zero between steps (the force pass leaves unloaded ones alone)
    prepare_scratch();
    build_mesh_candidates();
  } else {
    classify_active();
  }
}

void DemWorld::adopt_bodies() {
  scratch_.frozen_since_build.clear();  // how long its frozen grains have rested is not in the state
  scratch_.body_pair_start.clear();     // made again with the scratch, from this state's list
  scratch_.body_pairs.clear();
  init_coupled_state();
  scratch_.all_spheres = true;
  scratch_.max_radius = 0;
  for (std::size_t b = 0; b < state_.body_count(); ++b) {
    if (state_.body_sphere_count[b] != 1 || !state_.sphere_offset[state_.body_first_sphere[b]].isZero(0.0)) {
      scratch_.all_spheres = false;
    }
  }
  for (double r : state_.sphere_radius) scratch_.max_radius = std::max(scratch_.max_radius, r);
  refresh_mesh_speed_bounds();
}

void DemWorld::set_subdomain(DemSubdomain* subdomain, DemState state, std::size_t owned) {
  require_finished_state("set_subdomain");
  if (subdomain == nullptr) throw Error("set_subdomain: no subdomain");
  if (owned > state.body_count()) throw Error("set_subdomain: more owned grains than grains");
  subdomain_ = subdomain;
  owned_ = owned;
  const bool carried = state.neighbours.valid;
  set_state(std::move(state));
  if (!carried) return;  // the first step builds the list and the loads, as for a new world
  // The list from the carried histories now (no other rank is asked: every rank's ghosts are
  // exact copies), keeping the loads the state came with: the next drift uses them, as after a
  // restart in one process. The rebuild reorders the grains and zeroes the loads.
  std::vector<std::pair<std::uint32_t, std::uint32_t>> by_id(state_.body_count());
  for (std::size_t b = 0; b < by_id.size(); ++b) by_id[b] = {state_.body_id[b], static_cast<std::uint32_t>(b)};
  std::sort(by_id.begin(), by_id.end());
  std::vector<Vec3> force(state_.body_force.begin(), state_.body_force.end());
  std::vector<Vec3> torque(state_.body_torque.begin(), state_.body_torque.end());
  rebuild_neighbours();
  for (std::size_t b = 0; b < state_.body_count(); ++b) {
    const auto it = std::lower_bound(by_id.begin(), by_id.end(), std::make_pair(state_.body_id[b], std::uint32_t{0}));
    state_.body_force[b] = force[it->second];
    state_.body_torque[b] = torque[it->second];
  }
}

std::uint32_t DemWorld::add_body(std::uint32_t shape_index, double scale, int material, const Vec3& x,
                                 const Quat& q, const Vec3& v, const Vec3& w) {
  require_finished_state("add_body");
  if (shape_index >= model_.shapes.size()) throw Error("add_body: unknown shape index");
  if (material < 0 || material >= static_cast<int>(model_.materials.size())) {
    throw Error("add_body: unknown material index");
  }
  const ParticleShape& shape = model_.shapes[shape_index];
  const double rho = model_.materials[material].density;
  auto& st = state_;
  const std::uint32_t id = st.next_body_id++;
  st.body_x.push_back(x);
  st.body_v.push_back(v);
  st.body_w.push_back(w);
  st.body_q.push_back(q.normalized());
  st.body_force.push_back(Vec3::Zero());
  st.body_torque.push_back(Vec3::Zero());
  st.body_mass.push_back(rho * shape.volume * scale * scale * scale);
  st.body_inertia.push_back(rho * std::pow(scale, 5) * shape.inertia_per_density);
  st.body_first_sphere.push_back(static_cast<std::uint32_t>(st.sphere_x.size()));
  st.body_sphere_count.push_back(static_cast<std::uint32_t>(shape.spheres.size()));
  st.body_shape.push_back(shape_index);
  st.body_scale.push_back(scale);
  st.body_id.push_back(id);
  const Mat3 r = q.normalized().toRotationMatrix();
  for (const auto& s : shape.spheres) {
    const Vec3 off = s.offset * scale;
    st.sphere_x.push_back(x + r * off);
    st.sphere_offset.push_back(off);
    st.sphere_radius.push_back(s.radius * scale);
    st.sphere_body.push_back(static_cast<std::uint32_t>(st.body_x.size() - 1));
    st.sphere_material.push_back(material);
    st.sphere_id.push_back(st.next_sphere_id++);
    scratch_.max_radius = std::max(scratch_.max_radius, s.radius * scale);
  }
  if (!shape.is_sphere()) scratch_.all_spheres = false;
  if (!model_.mesh_bodies.empty()) refresh_mesh_speed_bounds();
  st.neighbours.valid = false;
  return id;
}

void DemWorld::remove_bodies(const std::vector<bool>& keep) {
  require_finished_state("remove_bodies");
  auto& st = state_;
  if (keep.size() != st.body_count()) throw Error("remove_bodies: mask size mismatch");
  DemState out;
  out.time = st.time;
  out.step = st.step;
  out.next_body_id = st.next_body_id;
  out.next_sphere_id = st.next_sphere_id;
  out.rng_state = st.rng_state;
  for (std::size_t b = 0; b < st.body_count(); ++b) {
    if (!keep[b]) continue;
    out.body_x.push_back(st.body_x[b]);
    out.body_v.push_back(st.body_v[b]);
    out.body_w.push_back(st.body_w[b]);
    out.body_q.push_back(st.body_q[b]);
    out.body_force.push_back(st.body_force[b]);
    out.body_torque.push_back(st.body_torque[b]);
    out.body_mass.push_back(st.body_mass[b]);
    out.body_inertia.push_back(st.body_inertia[b]);
    out.body_first_sphere.push_back(static_cast<std::uint32_t>(out.sphere_x.size()));
    out.body_sphere_count.push_back(st.body_sphere_count[b]);
    out.body_shape.push_back(st.body_shape[b]);
    out.body_scale.push_back(st.body_scale[b]);
    out.body_id.push_back(st.body_id[b]);
    for (std::uint32_t k = 0; k < st.body_sphere_count[b]; ++k) {
      const std::uint32_t s = st.body_first_sphere[b] + k;
      out.sphere_x.push_back(st.sphere_x[s]);
      out.sphere_offset.push_back(st.sphere_offset[s]);
      out.sphere_radius.push_back(st.sphere_radius[s]);
      out.sphere_body.push_back(static_cast<std::uint32_t>(out.body_x.size() - 1));
      out.sphere_material.push_back(st.sphere_material[s]);
      out.sphere_id.push_back(st.sphere_id[s]);
    }
  }
  // Contact history is dropped with the list; the next rebuild starts the survivors afresh.
  set_state(std::move(out));
}

void DemWorld::update_spheres() {
  const int team = team_size();
  auto& st = state_;
  if (scratch_.all_spheres) {
    // One sphere per body, same index: positions coincide.
    std::copy(st.body_x.begin(), st.body_x.end(), st.sphere_x.begin());
    return;
  }
  const long nb = static_cast<long>(st.body_count());
#pragma omp parallel for num_threads(team) if (team > 1) schedule(static)
  for (long b = 0; b < nb; ++b) {
    const Mat3 r = st.body_q[b].toRotationMatrix();
    const std::uint32_t first = st.body_first_sphere[b];
    for (std::uint32_t k = 0; k < st.body_sphere_count[b]; ++k) {
      st.sphere_x[first + k] = st.body_x[b] + r * st.sphere_offset[first + k];
    }
  }
}

std::string DemWorld::state_error() const {
  const auto& st = state_;
  const auto& s = model_.settings;
  for (std::size_t b = 0; b < owned_bodies(); ++b) {
    const Vec3& x = st.body_x[b];
    const Vec3& v = st.body_v[b];
    if (!x.allFinite() || !v.allFinite() || !st.body_w[b].allFinite()) {
      return fmt::format("step {} (t = {:.6g} s): particle id {} has a non-finite position or "
                         "velocity (last position ({:.6g}, {:.6g}, {:.6g}) m)",
                         st.step, st.time, st.body_id[b], x.x(), x.y(), x.z());
    }
    if ((x.array() < s.domain_lo.array()).any() || (x.array() > s.domain_hi.array()).any()) {
      return fmt::format(
          "step {} (t = {:.6g} s): particle id {} left the domain at ({:.6g}, {:.6g}, {:.6g}) m with velocity "
          "({:.4g}, {:.4g}, {:.4g}) m/s (domain [{:.4g}, {:.4g}, {:.4g}] - [{:.4g}, {:.4g}, {:.4g}])",
          st.step, st.time, st.body_id[b], x.x(), x.y(), x.z(), v.x(), v.y(), v.z(), s.domain_lo.x(),
          s.domain_lo.y(), s.domain_lo.z(), s.domain_hi.x(), s.domain_hi.y(), s.domain_hi.z());
    }
  }
  return {};
}

void DemWorld::check_state() const { stop_on(state_error()); }

void DemWorld::stop_on(const std::string& message) const {
  if (subdomain_) {
    // A collective: every rank stops here together, with the lowest failing rank's diagnostic.
    if (subdomain_->any(message.empty() ? 0u : 1u) == 0) return;
    throw SimulationError(subdomain_->first_error(message));
  }
  if (!message.empty()) throw SimulationError(message);
}

void DemWorld::step(bool next_step_follows) {
  auto& st = state_;
  if (!st.neighbours.valid) {
    update_spheres();
    rebuild_neighbours();
    compute_forces(false);
  }
  const auto drift_started = std::chrono::steady_clock::now();
  const double moved2 = drift_grains();
  phase_seconds_.drift += seconds_since(drift_started);
  st.time += model_.settings.time_step;
  ++st.step;
  // Every grain stays within skin/2 of its build position (pairs: relative motion < skin), and
  // each mesh within skin/2 of its pose at the mesh entries' build, so no centre moves a skin
  // in any body frame: a mesh that moved too far needs only its own entries made again.
  const double trigger = 0.5 * model_.settings.skin;
  if (subdomain_) {
    // The ranks rebuild together (a grain may migrate, and the ghosts are chosen for the list's
    // lifetime); between rebuilds the ghosts follow their owners at every step.
    constexpr unsigned kGrains = 1, kMesh = 2;
    unsigned want = moved2 > trigger * trigger ? kGrains : 0u;
    if (!want && !model_.mesh_bodies.empty() && mesh_travel_bound() > trigger) want = kMesh;
    const unsigned agreed = subdomain_->any(want);
    if (agreed & kGrains) {
      owned_ = subdomain_->migrate(st, owned_);
      adopt_bodies();
      rebuild_neighbours();
    } else {
      subdomain_->refresh_ghosts(st, owned_);
      if (agreed & kMesh) rebuild_mesh_entries();
    }
  } else if (moved2 > trigger * trigger) {
    rebuild_neighbours();
  } else if (!model_.mesh_bodies.empty() && mesh_travel_bound() > trigger) {
    rebuild_mesh_entries();
  }
  // With the second half kick, and the next step's drift unless this step's state is checked
  // (or the ghosts must follow their owners after the drift).
  const bool check = model_.settings.check_interval > 0 && st.step % model_.settings.check_interval == 0;
  compute_forces(true, next_step_follows && !check && !subdomain_);
  if (check) check_state();
}

void DemWorld::run(std::int64_t steps) {
  for (std::int64_t i = 0; i < steps; ++i) step(i + 1 < steps);
}

void DemWorld::require_finished_state(const char* what) const {
  if (drifted_ahead_) {
    throw std::logic_error(fmt::format("DemWorld::{} between step(true) and the next step(): the grains' state "
                                       "is a half step ahead",
                                       what));
  }
}

DemStats DemWorld::stats() const {
  require_finished_state("stats");
  const auto& st = state_;
  DemStats s;
  double v2sum = 0;
  const std::size_t nb = owned_bodies(), ns = owned_spheres();
  for (std::size_t b = 0; b < nb; ++b) {
    const double v2 = st.body_v[b].squaredNorm();
    v2sum += v2;
    s.max_speed = std::max(s.max_speed, std::sqrt(v2));
    s.translational_ke += 0.5 * st.body_mass[b] * v2;
    const Vec3 wb = st.body_q[b].conjugate() * st.body_w[b];
    s.kinetic_energy += 0.5 * wb.dot(st.body_inertia[b].cwiseProduct(wb));
  }
  s.kinetic_energy += s.translational_ke;
  s.rms_speed = nb ? std::sqrt(v2sum / static_cast<double>(nb)) : 0;
  const auto& nl = st.neighbours;
  if (nl.valid) {
    // With ghosts, a pair of an owned and a ghost sphere is counted by the rank that owns the
    // sphere with the lower id (the other rank lists the same pair).
    auto counted = [&](std::size_t i, std::uint32_t j) { return j < ns || st.sphere_id[i] < st.sphere_id[j]; };
    for (std::size_t i = 0; i < ns; ++i) {
      for (std::uint32_t p = nl.pair_start[i]; p < nl.pair_start[i + 1]; ++p) {
        const std::uint32_t j = nl.pair_j[p];
        if (!counted(i, j)) continue;
        ++s.neighbour_pairs;
        const double rs = st.sphere_radius[i] + st.sphere_radius[j];
        if ((st.sphere_x[j] - st.sphere_x[i]).squaredNorm() < rs * rs) ++s.contacts;
      }
      for (std::uint32_t p = nl.wall_start[i]; p < nl.wall_start[i + 1]; ++p) {
        Vec3 n;
        if (model_.walls[nl.wall_index[p]].distance(st.sphere_x[i], n) < st.sphere_radius[i]) ++s.wall_contacts;
      }
    }
  }
  s.max_overlap_ratio = scratch_.max_overlap_seen;
  const std::size_t owned_entries = nl.valid && !nl.mesh_start.empty() ? nl.mesh_start[ns] : 0;
  for (std::size_t p = 0; p < std::min(owned_entries, scratch_.mesh_load_count.size()); ++p) {
    s.mesh_contacts += scratch_.mesh_load_count[p];
  }
  if (nb == st.body_count()) {
    s.frozen_grains = static_cast<std::int64_t>(scratch_.frozen);
  } else {
    for (std::size_t b = 0; b < std::min(nb, scratch_.body_active.size()); ++b) s.frozen_grains += scratch_.body_active[b] ? 0 : 1;
  }
  return s;
}

}  // namespace helica
