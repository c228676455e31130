// The mutable state of a DEM simulation, as structure-of-arrays: bodies (rigid grains),
// their spheres, the Verlet neighbour list with per-contact history, time and step count.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "core/huge_pages.hpp"
#include "core/types.hpp"
#include "dem/contact.hpp"
#include "dem/motion.hpp"

namespace helica {

// Tangential history of one sphere-mesh contact region. `normal` is the contact normal in the
// BODY frame at the last step (zero: slot unused); it identifies the region at the next step.
struct MeshContactSlot {
  Vec3 normal = Vec3::Zero();
  Vec3 tangential = Vec3::Zero();  // world frame, as for walls
};
inline constexpr std::size_t kMeshSlots = 8;  // more regions of one body on one sphere: error

// Arrays that a neighbour rebuild frees and makes again (world.cpp): on 2 MB boundaries once
// 2 MB or larger, so that they come back in huge pages instead of a fresh small page per 4 KB.
using RebuiltVec3Array = std::vector<Vec3, HugePageAllocator<Vec3>>;

// Pairs are stored CSR by their first sphere i (the lower index at the last rebuild); j > i.
// Everything here is needed to continue a run bit-identically, so it is checkpointed.
struct NeighbourList {
  std::vector<std::uint32_t> pair_start;  // size n_spheres + 1
  std::vector<std::uint32_t> pair_j;
  // On 2 MB boundaries: with several threads a rebuild allocates it anew (world.cpp).
  std::vector<ContactHistory, HugePageAllocator<ContactHistory>> pair_history;
  std::vector<std::uint32_t> wall_start;  // size n_spheres + 1
  std::vector<std::uint16_t> wall_index;
  std::vector<ContactHistory> wall_history;
  // Mesh-body candidates: CSR by sphere, one entry per (sphere, mesh body) whose mesh came
  // within radius + skin of the sphere at the last rebuild; each entry owns kMeshSlots
  // history slots (one per touching region, matched step to step by the nearest normal).
  std::vector<std::uint32_t> mesh_start;  // size n_spheres + 1 (all zero without mesh bodies)
  std::vector<std::uint16_t> mesh_body;
  std::vector<MeshContactSlot> mesh_slots;  // kMeshSlots per entry
  double mesh_build_time = 0;               // simulation time of the last rebuild (body poses)
  std::vector<BodyKinematics> mesh_kinematics_at_build;  // per mesh body, at mesh_build_time
  RebuiltVec3Array position_at_build;     // per sphere
  // Per body, from its speed at the last full rebuild: 1 keeps a grain beyond the active
  // region active (DemSettings::active_rest_speed). Empty without that rule.
  std::vector<std::uint8_t> moving_at_build;
  std::int64_t builds = 0;
  bool valid = false;
};

struct DemState {
  double time = 0;
  std::int64_t step = 0;

  // Bodies: one per grain (a sphere is a one-sphere body). Hot arrays first.
  std::vector<Vec3> body_x;      // centre of mass, m
  std::vector<Vec3> body_v;      // m/s
  std::vector<Vec3> body_w;      // angular velocity, world frame, rad/s
  std::vector<Quat> body_q;      // body -> world rotation (principal axes)
  RebuiltVec3Array body_force;   // N, incl. gravity (filled by the step)
  RebuiltVec3Array body_torque;  // N m about the COM, world frame
  std::vector<double> body_mass;
  std::vector<Vec3> body_inertia;   // principal moments, kg m^2
  std::vector<std::uint32_t> body_first_sphere, body_sphere_count;
  std::vector<std::uint32_t> body_shape;  // index into DemModel::shapes
  std::vector<double> body_scale;         // size / shape's nominal size
  std::vector<std::uint32_t> body_id;     // persistent id (survives reordering)

  // Spheres: the contact elements.
  std::vector<Vec3> sphere_x;       // world position, m
  std::vector<Vec3> sphere_offset;  // body frame offset from the COM, m
  std::vector<double> sphere_radius;
  std::vector<std::uint32_t> sphere_body;
  std::vector<std::int32_t> sphere_material;
  std::vector<std::uint32_t> sphere_id;  // persistent id

  // Co-simulated mesh bodies (MeshBodySpec::coupled), one entry per mesh body: the kinematics
  // the coupler last set and the simulation time they hold at; in between the geometry moves
  // at those constant velocities (extrapolate_kinematics). Unused for prescribed bodies.
  std::vector<BodyKinematics> coupled_kinematics;
  std::vector<double> coupled_time;

  NeighbourList neighbours;
  std::uint32_t next_body_id = 0, next_sphere_id = 0;
  std::string rng_state;  // the bed builder's generator, so continued insertion is identical

  std::size_t body_count() const { return body_x.size(); }
  std::size_t sphere_count() const { return sphere_x.size(); }
};

}  // namespace helica
