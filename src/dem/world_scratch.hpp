// The DemWorld's working arrays: everything its passes derive from the state and reuse from one
// step to the next (not state: a checkpoint never holds them). Internal to src/dem/world*.cpp.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <utility>
#include <vector>

#include "core/huge_pages.hpp"
#include "dem/clump_rotation.hpp"
#include "dem/contact_batch.hpp"
#include "dem/model.hpp"
#include "dem/state.hpp"

namespace helica {

// The vectorised drift and finish loops read the Vec3 and Quat arrays as plain coordinates.
static_assert(sizeof(Vec3) == 3 * sizeof(double), "Vec3 must be three packed doubles");
static_assert(sizeof(Quat) == 4 * sizeof(double), "Quat must be four packed doubles");

// The coordinates of packed Vec3s (or Quats) as one array of doubles; null for an empty vector,
// whose data() may be null and must not be dereferenced, not even for a member.
template <class V>
inline auto coordinates(V& v) -> decltype(v.data()->data()) {
  return v.empty() ? nullptr : v.data()->data();
}

// Worst overlap and first crowded sphere one chunk of work saw (merged deterministically).
struct ForceScan {
  double worst = 0;
  long worst_sphere = -1;
  long crowded = -1;  // a sphere with more than kMeshSlots regions on one body
  void note(double overlap, double r_eff, long sphere) { note_ratio(overlap / r_eff, sphere); }
  void note_ratio(double ratio, long sphere) {
    if (ratio > worst) {
      worst = ratio;
      worst_sphere = sphere;
    }
  }
};

// Tangential history of a (sphere id, mesh body) entry, carried across rebuilds.
struct SavedMesh {
  std::uint64_t key;  // sphere id << 16 | body index
  std::array<MeshContactSlot, kMeshSlots> slots;
};

// Beds of grains of one or two spheres (bispheres), without frozen grains: the grain pairs of
// the neighbour list seen by body pair, so that the force pass tests a pair's (up to) four
// sphere pairs at once from the two bodies' contiguous positions instead of one gathered
// partner sphere at a time. Derived from the sphere-pair list by prepare_scratch; the list
// and its histories stay the state (checkpoints, rebuilds and the reference kernel use them).
struct BodyPair {
  std::uint32_t row_sphere;      // the first sphere of the body whose row this is
  std::uint32_t partner_sphere;  // the first sphere of the partner, a later body
  // Per row sphere, the list's pair with the partner's first candidate sphere; a row's two
  // partner spheres are consecutive in the sorted row, so its second pair follows it.
  std::uint32_t row_pair[2];
  std::uint8_t present;  // bit k: slot k (row sphere k / 2, partner sphere k % 2) is a candidate
  std::uint8_t held;     // bit k: its history may be nonzero (it touched at the last pass)
  std::uint32_t pair(unsigned k) const { return row_pair[k >> 1] + ((k & 1u) & (present >> (k & 2u))); }
};

// rebuild_neighbours' working arrays. While grains are frozen (an active region) they are
// kept from one rebuild to the next, and so are the capacities of the loads and build
// positions that a rebuild otherwise frees: such a rebuild walks the whole resting bed, and
// fresh pages, faulted in again at every rebuild, cost more than the walk (on the 1.35 m
// bed of bench/long_bed/, 2.5 of the 3.9 s of rebuilds). They are kept as well while all of
// them together stay under kKeptRebuildBytes (a bed of up to ~60,000 one-sphere grains):
// too little memory to be worth ~900 fresh pages at every rebuild (a 50,000-grain rebuild
// spent 9 of its 45 ms faulting the loads and build positions back in). Otherwise they are
// released after each rebuild, which keeps the rebuild's memory peak per grain where it was.
struct RebuildScratch {
  std::vector<std::uint8_t> was_still, still, carry_row, cell_moving, near_moving;
  std::vector<std::uint32_t> new_to_old, old_to_new, bucket_head, bucket_next, order;
  std::vector<std::uint32_t> cell_of, cell_start, cell_spheres, cell_fill;
  std::vector<std::uint64_t> key;
  std::vector<std::vector<std::pair<std::uint32_t, std::uint32_t>>> carried;  // per thread range
  std::vector<std::vector<std::uint32_t>> lists;                              // per thread range, the first unused
  std::vector<double> row_work, chunk_cost;
  std::vector<std::byte, HugePageAllocator<std::byte>> permute;  // reorder_bodies' gathers
  static constexpr std::size_t kKeptBytes = std::size_t{8} << 20;
};

struct WorldScratch {
  bool all_spheres = true;  // every grain is one sphere at its centre of mass
  double max_radius = 0;    // largest sphere radius, m
  std::vector<std::uint8_t> body_active, sphere_active;  // all 1 without an active region
  // Frozen spheres whose listed pairs all have frozen partners and that have no mesh entries:
  // the force pass has nothing to do for them and skips them (prepare_scratch; all 0 without
  // frozen grains).
  std::vector<std::uint8_t> sphere_idle;
  // The bodies that are not frozen, ascending (prepare_scratch; empty without frozen grains):
  // the clumps' drift goes through them in full blocks, so that its cost follows the active
  // grains (in index order a block spans many cells along x and is rarely all frozen).
  std::vector<std::uint32_t> active_bodies;
  // The bodies a force pass can load, ascending (prepare_scratch; empty without frozen grains):
  // the active ones, those with a sphere that is not idle, and the partners of such spheres.
  // Every other body's force and torque stay zero, so the pass neither clears nor finishes
  // them: its cost per step follows the grains near the bodies, not the bed's length.
  // chunk_loaded[c] is the first entry of force chunk c (size chunks + 1).
  std::vector<std::uint32_t> loaded_bodies, chunk_loaded;
  // The spheres that are not idle, ascending, and each chunk's first entry (the same way).
  std::vector<std::uint32_t> busy_spheres, chunk_busy;
  std::size_t frozen = 0;
  // Per body: frozen at the last full rebuild and at every classification since, so it has
  // not moved since that build (its sphere positions are those the list was built from). The
  // next rebuild takes the pairs among such grains from the old list instead of searching
  // them (rebuild_neighbours); all 0 after set_state, when nothing is known.
  std::vector<std::uint8_t> frozen_since_build;
  RebuildScratch rebuild;

  // Fast kernel: chunk c owns bodies [chunk_body[c], chunk_body[c+1]); its loads on later
  // bodies go to spill_force/spill_torque[c] (indexed from chunk_body[c+1]), added by the
  // owner after a barrier in chunk order (bit-identical for a fixed thread count).
  std::vector<std::uint32_t> chunk_body;
  std::vector<std::vector<Vec3>> spill_force, spill_torque;
  std::vector<ForceScan> chunk_scan;
  std::vector<std::vector<MeshContact>> chunk_contacts;
  std::vector<std::unique_ptr<ContactBatch>> chunk_batch;       // grain-grain contacts in flight
  std::vector<std::unique_ptr<ContactBatch>> chunk_wall_batch;  // grain-wall contacts in flight
  // Clump rotation blocks, one per force chunk for the finish's spin kick and one per thread
  // for the drift (the two never run at once). On the heap: as a local of the drift's frame,
  // just above rotate_clumps' then-spilled registers, the drift ran 48 % slower on Zen 5 than
  // with the block on the heap, at any of 16 placements within a page.
  std::vector<std::unique_ptr<ClumpBlock>> clump_blocks;
  void reserve_clump_blocks(std::size_t n) {
    while (clump_blocks.size() < n) clump_blocks.push_back(std::make_unique<ClumpBlock>());
  }
  std::vector<std::uint32_t> body_pair_start;  // per body + 1; empty when the bed does not qualify
  std::vector<BodyPair, HugePageAllocator<BodyPair>> body_pairs;
  // The held bits follow the histories only while every force pass goes through the body pairs;
  // a pass that did not (frozen grains) leaves them to be read again from the histories.
  bool body_pairs_held = false;
  std::vector<double> body_inv_inertia;  // 1 / smallest principal moment (rolling-torque cap)
  int grain_material = -1;  // the material of every sphere, or -1 when they differ

  // Reference kernel only.
  std::vector<Vec3> pair_force, pair_torque_i, pair_torque_j;
  std::vector<std::uint32_t> rev_start, rev_pair;
  std::vector<Vec3> wall_force, wall_torque;
  std::vector<Vec3> sphere_force, sphere_torque;

  // Mesh bodies: kinematics at the current force evaluation, per entry cached candidate
  // triangles, summed force/torque on the grain, and per contact the load on the body.
  std::vector<BodyKinematics> mesh_kin;
  std::vector<double> mesh_speed_bound;  // per body: bound on the surface speed near grains, m/s (refresh_mesh_speed_bounds)
  // Entry p's cached triangles: mesh_cand_tris[mesh_cand_start[p] .. mesh_cand_start[p+1]).
  std::vector<std::uint32_t> mesh_cand_start, mesh_cand_tris;
  std::vector<Vec3> mesh_force, mesh_torque;
  std::vector<std::uint32_t> mesh_load_count;
  std::vector<ContactLoad> mesh_loads;  // kMeshSlots per entry

  double max_overlap_seen = 0;  // at the last force evaluation (DemStats::max_overlap_ratio)
  std::uint32_t max_overlap_sphere = 0;
};

}  // namespace helica
