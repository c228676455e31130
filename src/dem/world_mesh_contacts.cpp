// The DemWorld's boundaries: walls and triangle-mesh bodies, their entries in the neighbour list
// with cached candidate triangles, their contact forces, and the loads summed per mesh body.
#include "dem/world.hpp"

#include <algorithm>
#include <array>
#include <chrono>

#include "core/wall_clock.hpp"

namespace helica {

namespace {

// Kinematics of grain sphere (centre xi, radius ri, body b) against a static boundary surface
// (wall or mesh: R* = R_i, m* = m_i); callers with a moving boundary subtract its velocity at
// the contact point c and its angular velocity. li = c - the body's centre of mass.
ContactKinematics boundary_kinematics(const DemState& st, std::uint32_t b, const Vec3& xi, double ri,
                                      double overlap, const Vec3& normal, double dt, Vec3& c, Vec3& li) {
  ContactKinematics k;
  k.overlap = overlap;
  k.normal = normal;
  c = xi + (ri - 0.5 * overlap) * normal;
  li = c - st.body_x[b];
  k.v_rel = st.body_v[b] + st.body_w[b].cross(li);
  k.w_rel = st.body_w[b];
  k.r_eff = ri;
  k.m_eff = st.body_mass[b];
  k.lever_i = li.norm();
  k.lever_j = 0;
  k.inv_inertia_i = 1.0 / st.body_inertia[b].minCoeff();
  k.inv_inertia_j = 0;
  k.dt = dt;
  k.radius_i = ri;
  k.radius_j = 0;  // a plane
  return k;
}

// A world point in the body frame of a mesh body with kinematics k.
Vec3 body_frame(const BodyKinematics& k, const Vec3& x) { return k.orientation.conjugate() * (x - k.position); }

// Whether a sphere at body-frame centre c with reach (radius + skin) can touch mesh body b.
bool within_bound(const MeshBodySpec& b, const Vec3& c, double reach) {
  const double r = b.bound_radius + reach;
  return (c - b.bound_centre).squaredNorm() < r * r;
}

}  // namespace

double DemWorld::mesh_travel_bound() const {
  // A grain that can touch body b lies within r + skin of its mesh, so within the bounding
  // sphere and cylinders grown by that reach; under a prescribed motion the mesh points it meets
  // move at most |v| + |omega| rho, rho their largest distance from the spin axis
  // (mesh_spin_radius; the ramp only slows them).
  double travel = 0;
  const auto& nl = state_.neighbours;
  for (std::size_t b = 0; b < model_.mesh_bodies.size(); ++b) {
    const MeshBodySpec& mb = model_.mesh_bodies[b];
    if (mb.coupled) {
      // No closed form: compare the pose now with the pose at the rebuild (mesh_point_travel).
      const BodyKinematics now = mesh_body_kinematics(b, state_.time);
      const BodyKinematics& then = nl.mesh_kinematics_at_build[b];
      travel = std::max(travel, mesh_point_travel(mb, then.pose(), now.pose(), scratch_.max_radius + model_.settings.skin));
      continue;
    }
    // Only the time since the rebuild during which the body moves counts (it rests before
    // motion_start).
    const double since = std::max(state_.neighbours.mesh_build_time, mb.motion_start);
    const double elapsed = std::max(0.0, state_.time - since);
    travel = std::max(travel, scratch_.mesh_speed_bound[b] * elapsed);
  }
  return travel;
}

std::vector<SavedMesh> DemWorld::save_mesh_history() const {
  // Keyed by (sphere id, body index); kept only where some region is live.
  const auto& st = state_;
  const auto& nl = st.neighbours;
  std::vector<SavedMesh> saved;
  if (!nl.valid) return saved;
  for (std::size_t i = 0; i + 1 < nl.mesh_start.size(); ++i) {
    for (std::uint32_t p = nl.mesh_start[i]; p < nl.mesh_start[i + 1]; ++p) {
      const MeshContactSlot* slot = &nl.mesh_slots[std::size_t(p) * kMeshSlots];
      if (slot[0].normal.isZero(0.0)) continue;  // slots fill from the front
      SavedMesh sm;
      sm.key = (std::uint64_t(st.sphere_id[i]) << 16) | nl.mesh_body[p];
      std::copy(slot, slot + kMeshSlots, sm.slots.begin());
      saved.push_back(sm);
    }
  }
  std::sort(saved.begin(), saved.end(), [](const SavedMesh& a, const SavedMesh& b) { return a.key < b.key; });
  return saved;
}

void DemWorld::rebuild_mesh_entries() {
  // The grain pair list stays; only the mesh entries are made again, from the same build
  // positions (so that a restart, which rebuilds the triangle lists from them, agrees) and the
  // body poses now. Valid while each grain stays within skin/2 of its build position (the
  // grain trigger) and the mesh moves less than skin/2 near grains (the mesh trigger).
  const auto started = std::chrono::steady_clock::now();
  build_mesh_entries(save_mesh_history(), state_.neighbours.position_at_build);
  ++mesh_rebuilds_;
  freeze_inactive();
  if (scratch_.frozen_since_build.size() == scratch_.body_active.size()) {
    for (std::size_t b = 0; b < scratch_.body_active.size(); ++b) scratch_.frozen_since_build[b] &= scratch_.body_active[b] ? 0 : 1;
  }
  prepare_scratch(false);
  rebuild_seconds_ += seconds_since(started);
}

void DemWorld::build_mesh_entries(const std::vector<SavedMesh>& saved_mesh, std::span<const Vec3> x) {
  // Entries for (sphere, body) with triangles within r + skin of x, with those triangles
  // cached (valid while the centre moves < skin in the body frame, which the rebuild triggers
  // guarantee, see step() and mesh_travel_bound).
  auto& st = state_;
  auto& nl = st.neighbours;
  const std::size_t ns = st.sphere_count();
  const double skin = model_.settings.skin;
  nl.mesh_start.assign(ns + 1, 0);
  nl.mesh_body.clear();
  nl.mesh_slots.clear();
  nl.mesh_build_time = st.time;
  scratch_.mesh_cand_start.assign(1, 0);
  scratch_.mesh_cand_tris.clear();
  if (!model_.mesh_bodies.empty()) {
    std::vector<BodyKinematics> kin(model_.mesh_bodies.size());
    for (std::size_t b = 0; b < kin.size(); ++b) kin[b] = mesh_body_kinematics(b, st.time);
    nl.mesh_kinematics_at_build = kin;
    // Each body's bounding sphere in the world frame: most spheres of a long bed are far from
    // every body and are turned away by it without the rotation into the body frame (with a
    // margin far above round-off, so that only the body-frame test decides the others).
    std::vector<Vec3> centre_world(kin.size());
    for (std::size_t b = 0; b < kin.size(); ++b) centre_world[b] = kin[b].pose().to_world(model_.mesh_bodies[b].bound_centre);
    // Sphere blocks taken by the threads as they come free (the entries crowd where the mesh
    // is, so equal ranges would not be equal work), each writing its own lists, joined in block
    // order: the same lists as one thread makes.
    struct Part {
      std::vector<std::uint16_t> body;
      std::vector<std::uint32_t> tris, ends;  // ends: each entry's end in tris
      std::vector<MeshContactSlot> slots;
    };
    const int team = team_size();
    const long nsl = static_cast<long>(ns);
    const std::size_t owned = owned_spheres();
    const long blocks = team > 1 ? std::min<long>(nsl, 8L * team) : 1;
    std::vector<Part> parts(static_cast<std::size_t>(std::max(blocks, 1L)));
#pragma omp parallel num_threads(team) if (team > 1)
    {
      std::vector<std::uint32_t> tris;
#pragma omp for schedule(dynamic, 1)
      for (long k = 0; k < blocks; ++k) {
        // Block 0 writes the lists themselves (their storage is kept from the last build).
        Part& own = parts[static_cast<std::size_t>(k)];
        std::vector<std::uint16_t>& body = k == 0 ? nl.mesh_body : own.body;
        std::vector<std::uint32_t>& cand = k == 0 ? scratch_.mesh_cand_tris : own.tris;
        std::vector<std::uint32_t>& ends = k == 0 ? scratch_.mesh_cand_start : own.ends;
        std::vector<MeshContactSlot>& slots = k == 0 ? nl.mesh_slots : own.slots;
        for (long s = nsl * k / blocks; s < nsl * (k + 1) / blocks; ++s) {
          const double reach = st.sphere_radius[s] + skin;
          const std::size_t entries_before = body.size();
          // A subdomain's ghosts get none: their owners compute their mesh contacts.
          const std::size_t bodies = static_cast<std::size_t>(s) < owned ? kin.size() : 0;
          for (std::size_t b = 0; b < bodies; ++b) {
            const MeshBodySpec& mb = model_.mesh_bodies[b];
            const double far = 1.001 * (mb.bound_radius + reach);
            if ((x[s] - centre_world[b]).squaredNorm() > far * far) continue;
            const Vec3 c = body_frame(kin[b], x[s]);
            if (!within_bound(mb, c, reach)) continue;
            mb.collider->candidates(c, reach, tris);
            if (tris.empty()) continue;
            body.push_back(static_cast<std::uint16_t>(b));
            cand.insert(cand.end(), tris.begin(), tris.end());
            ends.push_back(static_cast<std::uint32_t>(cand.size()));
            const std::uint64_t key = (std::uint64_t(st.sphere_id[s]) << 16) | b;
            auto it = std::lower_bound(saved_mesh.begin(), saved_mesh.end(), key,
                                       [](const SavedMesh& a, std::uint64_t k2) { return a.key < k2; });
            if (it != saved_mesh.end() && it->key == key) {
              slots.insert(slots.end(), it->slots.begin(), it->slots.end());
            } else {
              slots.resize(slots.size() + kMeshSlots);
            }
          }
          nl.mesh_start[s + 1] = static_cast<std::uint32_t>(body.size() - entries_before);  // counts, summed below
        }
      }
    }
    std::size_t entries = nl.mesh_body.size(), cand = scratch_.mesh_cand_tris.size();
    for (const Part& part : parts) entries += part.body.size(), cand += part.tris.size();
    nl.mesh_body.reserve(entries);
    nl.mesh_slots.reserve(entries * kMeshSlots);
    scratch_.mesh_cand_start.reserve(entries + 1);
    scratch_.mesh_cand_tris.reserve(cand);
    for (std::size_t k = 1; k < parts.size(); ++k) {
      Part& part = parts[k];
      const auto base = static_cast<std::uint32_t>(scratch_.mesh_cand_tris.size());
      nl.mesh_body.insert(nl.mesh_body.end(), part.body.begin(), part.body.end());
      scratch_.mesh_cand_tris.insert(scratch_.mesh_cand_tris.end(), part.tris.begin(), part.tris.end());
      for (std::uint32_t e : part.ends) scratch_.mesh_cand_start.push_back(base + e);
      nl.mesh_slots.insert(nl.mesh_slots.end(), part.slots.begin(), part.slots.end());
      part = Part{};
    }
    for (std::size_t s = 0; s < ns; ++s) nl.mesh_start[s + 1] += nl.mesh_start[s];
  }
}

void DemWorld::build_mesh_candidates() {
  // The same lists rebuild_neighbours() made: from the build positions and body poses.
  const auto& st = state_;
  const auto& nl = st.neighbours;
  scratch_.mesh_cand_start.assign(1, 0);
  scratch_.mesh_cand_tris.clear();
  if (nl.mesh_body.empty()) return;
  const std::vector<BodyKinematics>& kin = nl.mesh_kinematics_at_build;
  std::vector<std::uint32_t> tris;
  for (std::size_t s = 0; s < st.sphere_count(); ++s) {
    for (std::uint32_t p = nl.mesh_start[s]; p < nl.mesh_start[s + 1]; ++p) {
      const std::uint16_t b = nl.mesh_body[p];
      model_.mesh_bodies[b].collider->candidates(body_frame(kin[b], nl.position_at_build[s]),
                                                 st.sphere_radius[s] + model_.settings.skin, tris);
      scratch_.mesh_cand_tris.insert(scratch_.mesh_cand_tris.end(), tris.begin(), tris.end());
      scratch_.mesh_cand_start.push_back(static_cast<std::uint32_t>(scratch_.mesh_cand_tris.size()));
    }
  }
}

void DemWorld::accumulate_body_loads() {
  // Sequential, in sphere order: the sums do not depend on the thread count.
  const auto& nl = state_.neighbours;
  const double t = state_.time;
  for (std::size_t b = 0; b < body_loads_.size(); ++b) {
    body_loads_[b].kinematics = scratch_.mesh_kin[b];
    body_loads_[b].loads.reset(scratch_.mesh_kin[b].pose());
  }
  // The owned spheres' entries (all of them without a subdomain; the ghosts' loads are their
  // owners' to count).
  const std::size_t owned_entries = nl.mesh_start[owned_spheres()];
  for (std::size_t p = 0; p < owned_entries; ++p) {
    BodyLoadAccumulator& acc = body_loads_[nl.mesh_body[p]].loads;
    for (std::uint32_t c = 0; c < scratch_.mesh_load_count[p]; ++c) acc.add(scratch_.mesh_loads[p * kMeshSlots + c]);
  }
  if (subdomain_) {
    std::vector<BodyLoadAccumulator> sums;
    sums.reserve(body_loads_.size());
    for (const MeshBodyLoads& b : body_loads_) sums.push_back(b.loads);
    subdomain_->sum_body_loads(sums);
    for (std::size_t b = 0; b < body_loads_.size(); ++b) body_loads_[b].loads = std::move(sums[b]);
  }
  for (std::size_t b = 0; b < body_loads_.size(); ++b) {
    const MeshBodySpec& mb = model_.mesh_bodies[b];
    MeshBodyLoads& out = body_loads_[b];
    Vec3 axis = mb.motion.axis_world;
    if (mb.coupled) {
      // The spin axis rides on the body: carry the initial axis line with the current pose.
      const Quat turn = scratch_.mesh_kin[b].orientation * mb.initial_pose.orientation.conjugate();
      axis = (turn * mb.motion.axis_world).normalized();
      out.axis_point = scratch_.mesh_kin[b].position + turn * (mb.motion.axis_point - mb.initial_pose.position);
      out.omega = scratch_.mesh_kin[b].angular_velocity.dot(axis);
    } else {
      const double tm = t - mb.motion_start;
      out.omega = omega_at(mb.motion, tm);
      out.axis_point = axis_point_at(mb.motion, tm);
    }
    out.axis_world = axis;
    out.axis_torque = out.loads.axis_torque(out.axis_point, axis);
    out.drive_power = out.loads.drive_power(out.axis_point, axis, out.omega);
    out.rolling_drive_power = out.loads.rolling_drive_power(axis, out.omega);
  }
}

void DemWorld::mesh_entry_forces(std::uint32_t p, std::uint32_t i, std::vector<MeshContact>& contacts,
                                 ForceScan& scan, Vec3& force, Vec3& torque) {
  // Mesh body near sphere i (i = grain, j = body; docs/dem_mesh.md section 4).
  auto& st = state_;
  auto& nl = st.neighbours;
  const double dt = model_.settings.time_step;
  const Vec3 xi = st.sphere_x[i];
  const double ri = st.sphere_radius[i];
  const std::uint32_t bi = st.sphere_body[i];
  const std::uint16_t b = nl.mesh_body[p];
  const MeshBodySpec& mb = model_.mesh_bodies[b];
  const BodyKinematics& kin = scratch_.mesh_kin[b];
  mb.collider->query(body_frame(kin, xi), ri,
                     std::span<const std::uint32_t>(scratch_.mesh_cand_tris.data() + scratch_.mesh_cand_start[p],
                                                    scratch_.mesh_cand_start[p + 1] - scratch_.mesh_cand_start[p]),
                     contacts);
  MeshContactSlot* slots = &nl.mesh_slots[std::size_t(p) * kMeshSlots];
  std::array<MeshContactSlot, kMeshSlots> old;
  std::copy(slots, slots + kMeshSlots, old.begin());
  std::fill(slots, slots + kMeshSlots, MeshContactSlot{});
  std::array<bool, kMeshSlots> used{};
  if (contacts.size() > kMeshSlots && scan.crowded < 0) scan.crowded = i;
  const std::size_t n = std::min(contacts.size(), kMeshSlots);
  Vec3 f_sum = Vec3::Zero(), t_sum = Vec3::Zero();
  const PairParams& pp = model_.pair(st.sphere_material[i], mb.material);
  for (std::size_t c = 0; c < n; ++c) {
    const MeshContact& mc = contacts[c];
    // The region is the previous step's slot with the nearest normal (within 60 deg).
    int best = -1;
    double best_dot = 0.5;
    for (std::size_t q = 0; q < kMeshSlots; ++q) {
      if (used[q] || old[q].normal.isZero(0.0)) continue;
      const double d = old[q].normal.dot(mc.normal);
      if (d > best_dot) {
        best_dot = d;
        best = static_cast<int>(q);
      }
    }
    ContactHistory hist;
    if (best >= 0) {
      used[best] = true;
      hist.tangential = old[best].tangential;
    }
    Vec3 cp, li;
    ContactKinematics k = boundary_kinematics(st, bi, xi, ri, mc.overlap, -(kin.orientation * mc.normal), dt, cp, li);
    k.v_rel -= kin.point_velocity(cp);
    k.w_rel -= kin.angular_velocity;
    scan.note(k.overlap, k.r_eff, i);
    const ContactResult r = contact_forces(model_.settings.rolling, model_.settings.cohesion, pp, k, hist);
    slots[c].normal = mc.normal;
    slots[c].tangential = hist.tangential;
    const Vec3 rolling_torque = k.lever_i * r.rolling_on_i;
    f_sum += r.force_on_i;
    t_sum += li.cross(r.force_on_i) + rolling_torque;
    scratch_.mesh_loads[std::size_t(p) * kMeshSlots + c] = ContactLoad{cp, -r.force_on_i, -rolling_torque};
  }
  scratch_.mesh_load_count[p] = static_cast<std::uint32_t>(n);
  force = f_sum;
  torque = t_sum;
}

void DemWorld::wall_entry_forces(std::uint32_t p, std::uint32_t i, ForceScan& scan, Vec3& force, Vec3& torque) {
  auto& st = state_;
  auto& nl = st.neighbours;
  const Wall& wall = model_.walls[nl.wall_index[p]];
  const Vec3 xi = st.sphere_x[i];
  const double ri = st.sphere_radius[i];
  Vec3 n_out;
  const double gap = wall.distance(xi, n_out);
  if (gap >= ri) {
    nl.wall_history[p].tangential.setZero();
    force.setZero();
    torque.setZero();
    return;
  }
  Vec3 c, li;
  const ContactKinematics k =
      boundary_kinematics(st, st.sphere_body[i], xi, ri, ri - gap, -n_out, model_.settings.time_step, c, li);
  scan.note(k.overlap, k.r_eff, i);
  const PairParams& pp = model_.pair(st.sphere_material[i], wall.material);
  const ContactResult r =
      contact_forces(model_.settings.rolling, model_.settings.cohesion, pp, k, nl.wall_history[p]);
  force = r.force_on_i;
  torque = li.cross(r.force_on_i) + k.lever_i * r.rolling_on_i;
}

}  // namespace helica
