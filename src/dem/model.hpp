// The immutable description of a DEM simulation: materials and their pair table, particle
// shapes, walls, triangle-mesh bodies with prescribed motion and numerical settings. Built once.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "core/types.hpp"
#include "dem/body_loads.hpp"
#include "dem/contact.hpp"
#include "dem/mesh_collider.hpp"
#include "dem/motion.hpp"
#include "dem/shape.hpp"
#include "dem/wall.hpp"
#include "geometry/body_kind.hpp"
#include "materials/material.hpp"

namespace helica {

// Which implementation evaluates the contact forces. `fast` (default) accumulates straight into
// the bodies (threads own contiguous body ranges, spill buffers at the seams); `reference` is
// the plain per-pair-buffer path kept to verify it (same physics, differs only by round-off).
enum class ForceKernel { fast, reference };

// Whether the force pass prefetches each candidate partner's data a few pairs ahead. It pays
// once the grains' arrays outgrow the caches and costs instructions below that; `automatic` decides by the sphere count (kPrefetchFromSpheres). Results do not
// depend on it.
enum class PartnerPrefetch { automatic, on, off };

struct DemSettings {
  Vec3 gravity = Vec3(0, 0, -9.81);
  double time_step = 0;       // s
  double skin = 0;            // Verlet skin, m (rebuild when a sphere moved skin/2)
  RollingModel rolling = RollingModel::constant_torque;
  CohesionModel cohesion = CohesionModel::none;
  int threads = 1;
  ForceKernel kernel = ForceKernel::fast;
  PartnerPrefetch prefetch = PartnerPrefetch::automatic;
  // Below this many grains per thread a run uses one thread (same results, no team
  // synchronisation, which costs more than the work on a few hundred grains and collapses
  // when other jobs share the cores). Tests set 0 to exercise the threaded path.
  std::size_t min_grains_per_thread = 2000;
  double max_overlap_ratio = 0.2;  // stop if any overlap exceeds this fraction of R*
  Vec3 domain_lo = Vec3::Constant(-1e3), domain_hi = Vec3::Constant(1e3);  // leaving it stops
  int check_interval = 100;   // steps between NaN/domain/overlap checks
  // Viscous drag on every grain (F = -m rate v, T = -I rate w), 1/s. Zero in real runs; the
  // bed builder uses it to bring a freshly poured bed to rest faster.
  double drag_rate = 0;
  // Active region for travel over long beds: > 0 freezes every grain whose first sphere lies
  // farther than this (m) beyond the bounding spheres of all mesh bodies (judged at each
  // neighbour rebuild; frozen grains keep their place and push on active ones, but are not
  // moved and their mutual contacts are not evaluated). 0: every grain is simulated.
  double active_distance = 0;
  // A grain beyond active_distance still moving faster than this (m/s: |v| + |w| r of its first
  // sphere) stays active until it slows down, so that grains thrown or sliding away from a body
  // are not stopped in flight or on a slope. 0: beyond the distance every grain freezes.
  double active_rest_speed = 0;
};

// A rigid triangle-mesh boundary (screw, wheel, STL part) driven by a prescribed motion: its
// pose at simulation time t is evaluate_motion(motion, initial_pose, t - motion_start), so it
// needs no state of its own (a restart recomputes it from the time). Build it with
// make_mesh_body, which also fills the body-frame bounding sphere used for culling.
struct MeshBodySpec {
  std::string name;
  std::shared_ptr<const MeshCollider> collider;  // the mesh in the BODY frame, immutable
  std::shared_ptr<const TriangleMesh> mesh;      // the same mesh (for outputs and carving)
  int material = -1;                             // index into DemModel::materials
  Pose initial_pose;
  PrescribedMotion motion;
  double motion_start = 0;  // simulation time (s) at which the motion's clock reads 0
  // Co-simulated: the pose comes from a multibody engine through
  // DemWorld::set_mesh_body_kinematics (the prescribed motion is then ignored); the spin axis
  // for the axis torque is motion.axis_world / axis_point carried along with the body.
  bool coupled = false;
  // What the shape is, for the no-slip speed of vehicle parts: screws advance `pitch` per
  // turn, wheels roll on `rim_radius` (0 when not a screw / wheel).
  BodyKind shape_kind = BodyKind::mesh;
  double pitch = 0;        // m
  double rim_radius = 0;   // m
  SliceSpec slices;         // axial slices for the per-body force output
  Vec3 bound_centre = Vec3::Zero();  // body-frame bounding sphere of the mesh, m
  double bound_radius = 0;
  // Body-frame bounding cylinders about bound_centre, one along each body axis k: the mesh
  // lies within bound_half_length[k] of the centre along axis k and within bound_axis_radius[k]
  // of that axis. A screw spinning about its own axis moves its points by its radius, not by
  // its bounding sphere's (mesh_point_travel, mesh_spin_radius).
  Vec3 bound_half_length = Vec3::Zero();
  Vec3 bound_axis_radius = Vec3::Zero();
};

// Largest distance a body point within `reach` of body b's mesh moves between poses `then`
// and `now`: the bound centre's shift plus the rotation about it, the rotation bounded with the
// bounding sphere and with each axis cylinder, the smallest of those.
double mesh_point_travel(const MeshBodySpec& b, const Pose& then, const Pose& now, double reach);

// Largest distance from the prescribed spin axis (b.motion) of a body point within `reach` of
// the mesh, for the pose `pose` (the same for every pose of the motion: the spin keeps each
// body axis's angle to the spin axis and each point's distance from it).
double mesh_spin_radius(const MeshBodySpec& b, const Pose& pose, double reach);

// Builds the collider (throws helica::Error for an empty or non-finite mesh) and the bounding
// sphere (centre of the vertices' bounding box, radius to the farthest vertex).
MeshBodySpec make_mesh_body(std::string name, const TriangleMesh& mesh_in_body_frame, int material,
                            const Pose& initial_pose, const PrescribedMotion& motion,
                            const SliceSpec& slices = {}, double motion_start = 0);

struct DemModel {
  std::vector<Material> materials;
  std::vector<PairParams> pair_table;  // n_materials^2, symmetric
  std::vector<ParticleShape> shapes;
  std::vector<Wall> walls;
  std::vector<MeshBodySpec> mesh_bodies;  // at most 65535
  DemSettings settings;

  int material_index(const std::string& name) const;
  const PairParams& pair(int a, int b) const {
    return pair_table[static_cast<std::size_t>(a) * materials.size() + static_cast<std::size_t>(b)];
  }
  // Fills pair_table from a library (every pair of `materials` must have an interaction).
  void build_pair_table(const MaterialLibrary& lib);
};

}  // namespace helica
