// The DEM engine: owns the immutable model, the state and the scratch buffers, and advances
// the state with step() (velocity Verlet, Hertz-Mindlin contacts, Verlet neighbour lists,
// walls and triangle-mesh bodies with prescribed motion and per-body loads).
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "core/error.hpp"
#include "dem/model.hpp"
#include "dem/state.hpp"
#include "dem/subdomain.hpp"
#include "dem/world_scratch.hpp"

namespace helica {

struct DemStats {
  std::int64_t contacts = 0;       // sphere-sphere pairs in contact
  std::int64_t wall_contacts = 0;
  std::int64_t neighbour_pairs = 0;
  double kinetic_energy = 0;        // translational + rotational, J
  double translational_ke = 0;
  double max_speed = 0;
  double rms_speed = 0;
  double max_overlap_ratio = 0;     // max delta / R* over contacts
  std::int64_t mesh_contacts = 0;   // sphere-mesh contact regions at the last force evaluation
  std::int64_t frozen_grains = 0;   // outside the active region (DemSettings::active_distance)
};

// Loads of the grains on one mesh body at the last force evaluation (time state().time).
struct MeshBodyLoads {
  BodyKinematics kinematics;  // pose and velocities the loads were computed with
  BodyLoadAccumulator loads;  // force/torque world and body frame, rolling part, slices
  double omega = 0;           // spin rate about motion.axis_world, rad/s
  Vec3 axis_point = Vec3::Zero();  // current point on the spin axis, m
  Vec3 axis_world = Vec3::UnitZ(); // current spin axis direction (unit)
  double axis_torque = 0;          // torque about the spin axis, N m (incl. rolling)
  double drive_power = 0;          // -omega * axis_torque, W (> 0: grains resist the spin)
  double rolling_drive_power = 0;  // the rolling-friction part of drive_power, W
};

class DemWorld {
 public:
  explicit DemWorld(DemModel model);

  const DemModel& model() const { return model_; }
  const DemState& state() const { return state_; }
  // Whether the fast kernel takes the grain pairs by body pair (grains of one or two spheres, no
  // frozen grains; see BodyPair below) rather than by sphere row.
  bool grain_pairs_by_body() const { return !scratch_.body_pair_start.empty(); }
  // Replaces the whole state (restart); the neighbour list in it is used as is.
  void set_state(DemState state);
  // Domain decomposition (src/domain): this world holds one rank's part of a larger system, the
  // `owned` grains of `state` first and the ghosts after them; `subdomain` (which must outlive
  // the world) makes the collective calls. A valid neighbour list in `state` carries the
  // histories only: the list is built from them at once, the state's loads kept. Statistics and
  // checks then count the owned grains alone, and the body loads are those of every rank's grains.
  void set_subdomain(DemSubdomain* subdomain, DemState state, std::size_t owned);
  // Grains (and their spheres, the first ones) this world owns: all of them without a subdomain.
  std::size_t owned_bodies() const { return subdomain_ ? owned_ : state_.body_count(); }
  std::size_t owned_spheres() const {
    const std::size_t nb = owned_bodies();
    return nb == state_.body_count() ? state_.sphere_count() : state_.body_first_sphere[nb];
  }

  // Whether grain b (an index into the state) rests outside the active region now: it keeps its
  // place and velocities until a rebuild wakes it.
  bool grain_frozen(std::size_t b) const {
    return scratch_.frozen > 0 && b < scratch_.body_active.size() && !scratch_.body_active[b];
  }

  // Adds a grain of shape `shape` scaled by `scale`, COM at x, orientation q. Returns its id.
  std::uint32_t add_body(std::uint32_t shape, double scale, int material, const Vec3& x,
                         const Quat& q = Quat::Identity(), const Vec3& v = Vec3::Zero(),
                         const Vec3& w = Vec3::Zero());
  // Removes bodies for which keep[b] is false (e.g. grains above a bed's target height).
  void remove_bodies(const std::vector<bool>& keep);
  void set_rng_state(std::string s) { state_.rng_state = std::move(s); }

  // One step. With next_step_follows the caller promises to call step() again before it reads
  // any grain's position or velocity (moving coupled meshes and reading body loads in between
  // is fine): where it can, this step's closing walk over the grains then also makes the next
  // step's first half kick and drift, one walk instead of two (same operations, same bits).
  // The grains' state is complete after a step() without it; drifted_ahead() says otherwise.
  void step(bool next_step_follows = false);
  void run(std::int64_t steps);  // steps in a row, each followed by the next but the last
  bool drifted_ahead() const { return drifted_ahead_; }
  // Steps whose drift was made by the step before (not state; for tests and benchmarks).
  std::int64_t drifts_ahead() const { return drifts_ahead_; }

  DemStats stats() const;  // deterministic, sequential sums
  // Forces the neighbour list to be rebuilt at the next step (after external edits).
  void invalidate_neighbours() {
    require_finished_state("invalidate_neighbours");
    state_.neighbours.valid = false;
  }
  // Settling aid (see DemSettings::drag_rate); the bed builder switches it on and off.
  void set_drag_rate(double rate) { drag_rate_ = rate; }
  // One per DemModel::mesh_bodies, updated by every force evaluation (deterministic: summed
  // sequentially in sphere order); zero loads at the initial pose until the first step.
  const std::vector<MeshBodyLoads>& body_loads() const { return body_loads_; }
  // Wall-clock seconds spent rebuilding neighbour lists so far (for benchmarks; not state).
  double rebuild_wall_seconds() const { return rebuild_seconds_; }
  // Rebuilds of the mesh entries alone (the mesh moved, the grains did not): not state.
  std::int64_t mesh_only_rebuilds() const { return mesh_rebuilds_; }
  // Sphere pair rows the rebuilds took unchanged from the previous list (grains frozen by the
  // active region with only such grains around: nothing near them moved): not state.
  std::int64_t carried_pair_rows() const { return carried_rows_; }
  // Wall-clock seconds per phase of step() so far, for benchmarks (not state): the drift pass,
  // the force passes (pairs, walls, meshes; the whole team), within them each force chunk's own
  // busy time (the rest of the force time on that chunk's thread is waiting at the barrier),
  // and the closing sums and second kick.
  struct PhaseSeconds {
    double drift = 0, forces = 0, finish = 0;
    std::vector<double> chunk_forces;  // per force chunk (partition_chunks: 1, or 2 per thread)
  };
  const PhaseSeconds& phase_seconds() const { return phase_seconds_; }
  // Pose and velocities of mesh body b at simulation time t.
  BodyKinematics mesh_body_kinematics(std::size_t b, double t) const;
  // Co-simulation: sets the pose and velocities of coupled mesh body b (MeshBodySpec::coupled)
  // at the current time; until the next call it moves at these constant velocities. The
  // velocities are those of the body-frame origin (BodyKinematics::position).
  void set_mesh_body_kinematics(std::size_t b, const BodyKinematics& kinematics);

 private:
  // Threads to use: DemSettings::threads, or 1 for a system too small to repay the team's
  // synchronisation (DemSettings::min_grains_per_thread). Results do not depend on it: the
  // work split (chunks) follows DemSettings::threads alone.
  int team_size() const {
    const int t = model_.settings.threads;
    return t > 1 && state_.body_count() >= model_.settings.min_grains_per_thread * static_cast<std::size_t>(t) ? t : 1;
  }
  void require_finished_state(const char* what) const;  // throws std::logic_error after step(true)
  void check_state() const;
  std::string state_error() const;  // check_state's message, "" when the state passes
  // Throws SimulationError with `message`, or with the first rank's when a subdomain is set
  // (every rank then stops at the same point with the same diagnostic).
  void stop_on(const std::string& message) const;
  // The scratch that follows from the bodies alone, after the state's bodies were replaced.
  void adopt_bodies();
  void init_coupled_state();  // sizes DemState::coupled_* for the model's mesh bodies
  void update_spheres();

  // Neighbour list (world_neighbours.cpp).
  void rebuild_neighbours();
  // Sorts bodies (and their spheres) by cell; new_to_old becomes the spheres' new-to-old index
  // map, or empty when the order did not change.
  void reorder_bodies(std::vector<std::uint32_t>& new_to_old);
  // Scratch derived from the neighbour list; bodies_changed = false (a mesh-only rebuild: same
  // bodies, same order) keeps what depends on the bodies alone.
  void prepare_scratch(bool bodies_changed = true);
  void build_body_pairs();
  void refresh_body_pair_held();
  void partition_chunks();  // chunk_body and spill sizes from the current neighbour list
  // The rebuild's working arrays stay allocated between rebuilds (RebuildScratch) with frozen
  // grains, or for a bed whose arrays total under RebuildScratch::kKeptBytes: the loads, build
  // positions and inverse inertias (56 B per body, 24 per sphere) and ~48 B per sphere of
  // working arrays.
  bool small_bed() const {
    return 56 * state_.body_count() + 72 * state_.sphere_count() < RebuildScratch::kKeptBytes;
  }
  bool keep_rebuild_buffers() const { return scratch_.frozen > 0 || small_bed(); }

  // Active region (world_active_region.cpp).
  // Active-region flags from the build positions and body poses of the last rebuild (so a
  // restart reproduces them); returns the number of frozen grains.
  std::size_t classify_active();
  // The same rule for sphere positions x and mesh-body kinematics kin: body_active[b] is 0 for
  // a grain out of every body's reach; returns how many are.
  std::size_t classify_bodies(std::span<const Vec3> x, const std::vector<BodyKinematics>& kin,
                              std::vector<std::uint8_t>& body_active) const;
  // At a full rebuild: which grains move faster than DemSettings::active_rest_speed
  // (NeighbourList::moving_at_build).
  void mark_moving_grains();
  void freeze_inactive();  // classify_active(), then stop the grains it froze
  // Zero the frozen grains' loads, and with `velocities` their velocities and spins.
  void stop_frozen(bool velocities);

  // Walls and mesh bodies (world_mesh_contacts.cpp).
  void build_mesh_candidates();  // per-entry triangle lists from position_at_build
  std::vector<SavedMesh> save_mesh_history() const;  // sorted by key
  // Mesh entries (and their triangle lists) for spheres at positions x, body poses now.
  void build_mesh_entries(const std::vector<SavedMesh>& saved, std::span<const Vec3> x);
  // Mesh entries alone, when only the mesh bodies moved too far since the last build.
  void rebuild_mesh_entries();
  // The mesh entry p of sphere i: contact forces and the per-contact loads on the body;
  // returns the force and torque on the grain about its body's centre of mass.
  void mesh_entry_forces(std::uint32_t p, std::uint32_t i, std::vector<MeshContact>& contacts, ForceScan& scan,
                         Vec3& force, Vec3& torque);
  // The wall entry p of sphere i: force and torque on the grain about its body's centre of mass
  // (zero, with the history cleared, when the wall is out of reach).
  void wall_entry_forces(std::uint32_t p, std::uint32_t i, ForceScan& scan, Vec3& force, Vec3& torque);
  void accumulate_body_loads();
  // |v| + |omega| mesh_spin_radius per prescribed body, for the largest grain radius now.
  void refresh_mesh_speed_bounds();
  double mesh_travel_bound() const;  // max distance a mesh point near a grain moved since the rebuild

  // Force pass (world_forces.cpp).
  // Loads at the current positions (dispatches on DemSettings::kernel); `kick`: then the
  // second half kick of the step, fused into the same pass over the bodies.
  // drift_next: the next step's first kick and drift ride on the finish (can_drift_ahead()).
  void compute_forces(bool kick, bool drift_next = false);
  bool can_drift_ahead() const;
  template <bool Spheres, class Rolling, class Cohesion, bool Prefetch>
  void force_chunk(std::size_t chunk, std::vector<MeshContact>& contacts, ForceScan& scan);
  bool prefetch_partners() const;  // DemSettings::prefetch resolved for the current grains
  // Adds the spills of earlier chunks, gravity and drag; `kick`: and the second half kick.
  // Returns the largest squared displacement from the build positions when it drifts too.
  double finish_chunk(std::size_t chunk, bool kick, bool drift_next);
  void check_scan(const ForceScan& scan) const;  // throws on a crowded sphere or a deep overlap
  std::string scan_error(const ForceScan& scan) const;  // check_scan's message, "" when it passes
  bool scan_stops(const ForceScan& scan) const;   // whether check_scan would throw
  ForceScan merged_chunk_scans() const;           // the force chunks' scans as one serial scan's

  // Reference kernel (world_reference.cpp): per-pair result buffers, then a gather per sphere.
  void compute_forces_reference();

  // Integration and clumps (world_integrate.cpp).
  // The step's first half kick and drift of every grain that moves, the spheres moved with
  // their bodies; returns the largest squared displacement since the last rebuild.
  double drift_grains();
  void first_kick_and_drift(std::uint32_t body);  // velocity Verlet of a one-sphere grain
  // The same for the clumps bodies[0..n) (ascending, n at most kClumpBlock), their rotations and spheres;
  // returns the largest squared displacement of their spheres since the last rebuild.
  double drift_clumps(const std::uint32_t* bodies, std::size_t n, ClumpBlock& block);
  // After rotate_clumps on the block: orientations and spins stored (the block's bodies beyond
  // the series' range rotated one by one), spheres placed; returns their largest squared
  // displacement since the last rebuild.
  double place_clumps(const std::uint32_t* bodies, std::size_t n, ClumpBlock& block);
  // finish_chunk's walk for clumps with the next step's first kick and drift (drift_next).
  double finish_and_drift_clumps(std::uint32_t b_begin, std::uint32_t b_end, ClumpBlock& block);
  // Orientation, spin, torque and principal moments of bodies[0..n) (ascending) into the block.
  void load_clump_block(const std::uint32_t* bodies, std::size_t n, ClumpBlock& block) const;
  void second_kick(std::uint32_t body);

  DemModel model_;
  DemState state_;
  DemSubdomain* subdomain_ = nullptr;  // domain decomposition: the other ranks (set_subdomain)
  std::size_t owned_ = 0;              // with a subdomain: bodies [0, owned_) are this rank's
  double drag_rate_ = 0;
  // The next step's first kick and drift are done (step(true)); moved2_ahead_ is their largest
  // squared displacement from the build positions.
  bool drifted_ahead_ = false;
  double moved2_ahead_ = 0;
  std::int64_t drifts_ahead_ = 0;
  std::vector<MeshBodyLoads> body_loads_;
  WorldScratch scratch_;  // reused every step (no allocation inside step() except at rebuilds)
  // Timers and counters for benchmarks (not state).
  double rebuild_seconds_ = 0;
  PhaseSeconds phase_seconds_;
  std::int64_t mesh_rebuilds_ = 0;
  std::int64_t carried_rows_ = 0;  // pair rows taken from the old list, for the timing report
};

}  // namespace helica
