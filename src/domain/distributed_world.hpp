// One DEM system over MPI ranks: each rank steps the grains of its brick with ghost copies of
// the other ranks' grains within contact range, and the ranks sum what the system reports.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "dem/subdomain.hpp"
#include "dem/world.hpp"
#include "domain/brick_tree.hpp"
#include "parallel/ranks.hpp"

namespace helica {

struct DistributedOptions {
  // Every this many agreed rebuilds the ranks compare their work (grains and listed contacts)
  // and cut the bricks again when the busiest exceeds the mean by more than `imbalance`.
  int rebalance_every = 10;
  double imbalance = 0.10;
};

// Counters of the decomposition (not state): for reports and benchmarks.
struct DecompositionCounters {
  std::int64_t migrations = 0;      // agreed rebuilds (each moves grains to their new ranks)
  std::int64_t grains_moved = 0;    // owned grains that went to another rank, this rank
  std::int64_t rebalances = 0;      // times the bricks were cut again
  std::int64_t ghost_updates = 0;   // steps whose ghosts followed their owners
  std::int64_t frozen_unsent = 0;   // ghost updates not sent, this rank: grains resting outside the active region
  double exchange_seconds = 0;      // wall time in this rank's exchanges and sums (migrations too)
  double migration_seconds = 0;     // of which in migrations
};

// Where the whole state a DistributedWorld starts from is held.
enum class WholeState {
  on_every_rank,  // each rank read it (or was sent it) and keeps its share
  on_rank0,       // rank 0 alone holds it and sends each rank its share (the others pass an empty state)
};

namespace domain_detail {
struct Parcel;
}

class DistributedWorld final : public DemSubdomain {
 public:
  // Every rank passes the same model and the whole state (a bed or a checkpoint), on every rank
  // or on rank 0 alone (`held`); each keeps its brick's grains and their neighbours, and builds
  // its neighbour list with the state's contact histories. Either way the same bits.
  DistributedWorld(const Ranks& ranks, DemModel model, const DemState& whole, DistributedOptions options = {},
                   WholeState held = WholeState::on_every_rank);
  DistributedWorld(const DistributedWorld&) = delete;  // the world keeps a pointer to this
  DistributedWorld& operator=(const DistributedWorld&) = delete;

  void step() { world_.step(); }
  void run(std::int64_t steps) {
    for (std::int64_t i = 0; i < steps; ++i) world_.step();
  }
  double time() const { return world_.state().time; }
  std::int64_t step_count() const { return world_.state().step; }
  const DemWorld& local() const { return world_; }  // this rank's grains (owned first) and ghosts
  // The same, for a co-simulator that sets the coupled bodies' poses: every rank must set the
  // same ones (a multibody model run on every rank from the same summed loads does).
  DemWorld& local_for_coupling() { return world_; }
  const BrickTree& bricks() const { return tree_; }
  const DecompositionCounters& counters() const { return counters_; }
  // The loads of every rank's grains on each mesh body (the same bits on every rank).
  const std::vector<MeshBodyLoads>& body_loads() const { return world_.body_loads(); }
  // The same pose on every rank (MuJoCo runs on one rank; its poses are broadcast).
  void set_mesh_body_kinematics(std::size_t b, const BodyKinematics& k) { world_.set_mesh_body_kinematics(b, k); }

  // Collectives.
  DemStats stats() const;  // the whole system's
  std::int64_t grain_count() const;
  std::int64_t sphere_count() const;
  // The whole state on rank 0, grains in id order, with its neighbour list and histories (a
  // serial world continues from it, and any rank count starts from it); empty on other ranks.
  DemState gathered_state() const;

  // DemSubdomain.
  unsigned any(unsigned mine) override;
  std::size_t migrate(DemState& state, std::size_t owned) override;
  void refresh_ghosts(DemState& state, std::size_t owned) override;
  void sum_body_loads(std::vector<BodyLoadAccumulator>& loads) override;
  std::string first_error(const std::string& mine) override;

 private:
  // The grains, ghosts and histories of rank `only` (or of every rank, in one pass) in `whole`.
  std::vector<domain_detail::Parcel> parcels_of(const DemState& whole, int only, bool every_rank) const;
  // Bytes of one ghost grain's update (position, velocities, orientation, sphere positions).
  static std::size_t ghost_bytes(const DemState& state, std::size_t b);
  // The ghost maps from the body ids of the last migration to the world's current order.
  void map_ghosts(const DemState& state);
  // Work per owned grain from the world's neighbour list (for the bricks).
  std::vector<std::int64_t> owned_work(const DemState& state, std::size_t owned) const;
  void recut(const DemState& state, std::size_t owned);

  const Ranks& ranks_;
  DistributedOptions options_;
  BrickTree tree_;
  double max_bound_ = 0;  // largest grain bounding radius (centre to farthest sphere surface), m
  double skin_ = 0;
  // Ghost lists (body ids, ascending) of the last migration: sent to each rank, got from each.
  std::vector<std::vector<std::uint32_t>> send_ids_, recv_ids_;
  // The same as indices into the world's current arrays, and the bytes each rank sends here.
  std::vector<std::vector<std::uint32_t>> send_index_, recv_index_;
  std::vector<std::size_t> recv_bytes_;
  std::int64_t mapped_builds_ = -1;
  bool maps_stale_ = true;
  std::int64_t agreed_rebuilds_ = 0;
  mutable DecompositionCounters counters_;
  DemWorld world_;  // last: constructed with the rest in place
};

}  // namespace helica
