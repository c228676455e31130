#include "dem/world.hpp"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstring>
#include <functional>
#include <limits>
#include <memory>
#include <new>
#include <numeric>
#include <stdexcept>

#include <fmt/format.h>
#include <omp.h>
#if defined(__AVX__)
#include <immintrin.h>
#endif

#include "core/error.hpp"
#include "core/huge_pages.hpp"
#include "dem/clump_rotation.hpp"

namespace helica {

// The vectorised drift and finish loops read the Vec3 arrays as plain coordinates.
static_assert(sizeof(Vec3) == 3 * sizeof(double), "Vec3 must be three packed doubles");
static_assert(sizeof(Quat) == 4 * sizeof(double), "Quat must be four packed doubles");

namespace {

// R I^-1 R^T v for a body with principal moments `inertia` and rotation r.
Vec3 apply_inverse_inertia(const Mat3& r, const Vec3& inertia, const Vec3& v) {
  return r * (r.transpose() * v).cwiseQuotient(inertia);
}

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
  return k;
}

// A world point in the body frame of a mesh body with kinematics k.
Vec3 body_frame(const BodyKinematics& k, const Vec3& x) { return k.orientation.conjugate() * (x - k.position); }

// Whether a sphere at body-frame centre c with reach (radius + skin) can touch mesh body b.
bool within_bound(const MeshBodySpec& b, const Vec3& c, double reach) {
  const double r = b.bound_radius + reach;
  return (c - b.bound_centre).squaredNorm() < r * r;
}

// How far ahead in a neighbour list the force pass prefetches the partner grain (16: best of
// 16 / 24 / 32 at 200k grains on the 2-core bench VM).
constexpr std::uint32_t kPrefetchPairsAhead = 16;
constexpr std::uint32_t kPrefetchBodyPairsAhead = 8;

// Four doubles as one vector (GCC's vector extension: AVX on -march=native builds, pairs of SSE2
// registers in the portable one), for a body pair's 2 x 2 sphere distances.
using Lanes4 = double __attribute__((vector_size(32)));
using LaneMask4 = std::int64_t __attribute__((vector_size(32)));
// For a body pair's touching mask, its slots in order (the first popcount lanes), e.g. 0b1010 ->
// 1, 3: appended to the touching list in one write.
using SlotLanes = std::uint32_t __attribute__((vector_size(16)));
constexpr SlotLanes kTouchingSlots[16] = {
    {0, 0, 0, 0}, {0, 0, 0, 0}, {1, 0, 0, 0}, {0, 1, 0, 0}, {2, 0, 0, 0}, {0, 2, 0, 0}, {1, 2, 0, 0}, {0, 1, 2, 0},
    {3, 0, 0, 0}, {0, 3, 0, 0}, {1, 3, 0, 0}, {0, 1, 3, 0}, {2, 3, 0, 0}, {0, 2, 3, 0}, {1, 2, 3, 0}, {0, 1, 2, 3}};
inline unsigned lane_bits(LaneMask4 m) {
#if defined(__AVX__)
  return static_cast<unsigned>(_mm256_movemask_pd(reinterpret_cast<__m256d>(m)));
#else
  return static_cast<unsigned>((m[0] & 1) | (m[1] & 2) | (m[2] & 4) | (m[3] & 8));
#endif
}
// PartnerPrefetch::automatic prefetches from this many spheres on. On the Zen 5 bench VM the
// 50k sphere bed ran 6.6 % faster without, the 50k bisphere bed (100k spheres) 3.2 %, and the
// 200k sphere bed the same within 1 %; on the Zen 3 VM the prefetch paid at 200k (BENCHMARKS.md,
// stops 8 and 16).
constexpr std::size_t kPrefetchFromSpheres = 150000;

// Force chunks per thread (with more than one thread), each thread running a contiguous run of
// them. With one chunk per thread on the 50k bed, the upper chunk ran ~25 % slower than the
// lower whenever the two ran at once, on either thread (2-3 % apart one after the other; the
// cause is not known); with two per thread each thread's run took its serial time and the
// 2-thread step was 1.165x faster, with 3 about the same, 4 1.14x, 8 1.05x, 16 0.99x
// (spill sums; BENCHMARKS.md, stop 9).
constexpr std::size_t kForceChunksPerThread = 2;

// Wall-clock seconds since t (the phase and rebuild timers of benchmarks; not state).
double seconds_since(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
}

// Runs body(t, first, last) on each thread t of a team of `team`, [first, last) its contiguous
// part of [0, n); returns the number of parts (the threads OpenMP gave), which the caller joins
// in order so that the result is the one-thread result.
// With `work` (n + 1 running sums of a per-item cost), the parts are of equal cost instead of
// equal length.
template <class Body>
long for_thread_ranges(int team, long n, Body&& body, const std::vector<double>* work = nullptr) {
  long ranges = 1;
  auto bound = [&](long t, long nt) -> long {
    if (work == nullptr || t == 0 || t == nt) return n * t / nt;
    const double target = work->back() * static_cast<double>(t) / static_cast<double>(nt);
    return static_cast<long>(std::lower_bound(work->begin(), work->end(), target) - work->begin());
  };
#pragma omp parallel num_threads(team) if (team > 1)
  {
    const long nt = omp_get_num_threads(), t = omp_get_thread_num();
#pragma omp single
    ranges = nt;
    body(t, bound(t, nt), bound(t + 1, nt));
  }
  return ranges;
}

// Empties a rebuild's working array: its storage stays for the next rebuild when `keep`
// (DemWorld::keep_rebuild_buffers: grains frozen, or a small bed), else it is freed (the
// rebuild's memory peak).
template <class V>
void empty_array(V& v, bool keep) {
  if (keep) {
    v.clear();
  } else {
    V().swap(v);
  }
}

// v[n] becomes the old v[new_to_old[n]], in place by following the permutation's cycles: no
// second copy of the array (the rebuild's peak memory) and no fresh pages to fault in.
template <class V>
void permute(V& v, const std::vector<std::uint32_t>& new_to_old, std::vector<bool>& done) {
  done.assign(v.size(), false);
  for (std::size_t start = 0; start < v.size(); ++start) {
    if (done[start]) continue;
    typename V::value_type first = std::move(v[start]);
    std::size_t k = start;
    for (;;) {
      done[k] = true;
      const std::size_t from = new_to_old[k];
      if (from == start) break;
      v[k] = std::move(v[from]);
      k = from;
    }
    v[k] = std::move(first);
  }
}

// v[n] becomes the old v[new_to_old[n]] by a gather into `scratch` (room for v) and a copy back,
// both split over the team: reads and writes stream. On arrays beyond the caches a cycle walk
// jumps: a bed's grains keep shifting along the cell order as others change cells, so most
// cycles step hundreds of places at a time (1,000,000 grains: ~0.3 s of a ~0.9 s rebuild).
template <class V>
void permute_gathered(V& v, const std::vector<std::uint32_t>& new_to_old, std::byte* scratch, int team) {
  using T = typename V::value_type;
  T* const tmp = reinterpret_cast<T*>(scratch);
  const long n = static_cast<long>(v.size());
#pragma omp parallel num_threads(team) if (team > 1)
  {
#pragma omp for schedule(static)
    for (long k = 0; k < n; ++k) new (tmp + k) T(v[new_to_old[k]]);
#pragma omp for schedule(static)
    for (long k = 0; k < n; ++k) v[k] = tmp[k];
  }
}

// Room for n elements in a freed (or kept) huge-page array, the first n advised before their
// first touch (huge_pages.hpp); the headroom of a kept block is left as it is.
template <class V>
void reserve_huge(V& v, std::size_t n) {
  if (v.capacity() < n) {
    V().swap(v);
    v.reserve(n);
  }
  advise_huge_pages(v.data(), n * sizeof(typename V::value_type));
}

// A batch slot's material-pair parameters (grain pairs of a mixed bed, walls).
[[gnu::always_inline]] inline void fill_pair_params(ContactBatch& b, std::size_t k, const PairParams& pp) {
  b.e_star[k] = pp.e_star;
  b.g_star[k] = pp.g_star;
  b.damping[k] = pp.damping_factor;
  b.friction[k] = pp.friction;
  b.rolling[k] = pp.rolling_friction;
}

// Where a grain-pair batch slot reads its partner's values (sphere j, body bj).
struct PartnerArrays {
  const double* radius;          // per sphere
  const std::int32_t* material;  // per sphere
  const double* mass;            // per body
  const double* inv_inertia;     // per body
  const Vec3* v;                 // per body
  const Vec3* w;                 // per body
};

// Batch slot k for sphere pair p: sphere i of body bi, whose values the caller has at hand,
// and sphere j of body bj, read from `partner`; d = x_j - x_i, h the tangential history.
// `params_i` is the pair table's row of i's material, null where every slot already holds
// the one pair of a single-material bed. The sphere rows and the bisphere body pairs fill
// through this. Scalars, not Vec3 references, for d: a reference made GCC keep the partner's
// position on the stack and read it back, a store-to-load round trip before the contact test.
[[gnu::always_inline]] inline void fill_grain_slot(ContactBatch& b, std::size_t k, std::uint32_t p, std::uint32_t i,
                                                   std::uint32_t bi, std::uint32_t j, std::uint32_t bj, double dx,
                                                   double dy, double dz, double dist2, double ri, double mbi,
                                                   double inv_ii, double vix, double viy, double viz, double wix,
                                                   double wiy, double wiz, const Vec3& h, const PartnerArrays& partner,
                                                   const PairParams* params_i) {
  b.dx[k] = dx;
  b.dy[k] = dy;
  b.dz[k] = dz;
  b.dist2[k] = dist2;
  b.ri[k] = ri;
  b.rj[k] = partner.radius[j];
  b.mi[k] = mbi;
  b.mj[k] = partner.mass[bj];
  b.inv_ii[k] = inv_ii;
  b.inv_ij[k] = partner.inv_inertia[bj];
  // The row side's velocities as scalars and the partner's read in place: Vec3 copies went
  // through the stack (a 16-byte store, then 8-byte loads), ~3 % of the sphere bed's loop
  // (BENCHMARKS.md, stop 23).
  const double* const vj = partner.v[bj].data();
  b.vx[k] = vix - vj[0];
  b.vy[k] = viy - vj[1];
  b.vz[k] = viz - vj[2];
  const double* const wj = partner.w[bj].data();
  b.wix[k] = wix;
  b.wiy[k] = wiy;
  b.wiz[k] = wiz;
  b.wjx[k] = wj[0];
  b.wjy[k] = wj[1];
  b.wjz[k] = wj[2];
  b.hx[k] = h.x();
  b.hy[k] = h.y();
  b.hz[k] = h.z();
  if (params_i != nullptr) fill_pair_params(b, k, params_i[partner.material[j]]);
  b.pair[k] = p;
  b.body_i[k] = bi;
  b.body_j[k] = bj;
  b.sphere_i[k] = i;
}

// A clump slot's lever arms: each sphere's centre from its body's centre of mass.
[[gnu::always_inline]] inline void fill_lever_arms(ContactBatch& b, std::size_t k, const Vec3& oi, const Vec3& oj) {
  b.oix[k] = oi.x();
  b.oiy[k] = oi.y();
  b.oiz[k] = oi.z();
  b.ojx[k] = oj.x();
  b.ojy[k] = oj.y();
  b.ojz[k] = oj.z();
}

}  // namespace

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

void DemWorld::set_state(DemState state) {
  require_finished_state("set_state");
  state_ = std::move(state);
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

void DemWorld::reorder_bodies(std::vector<std::uint32_t>& sphere_order) {
  // Bodies (and their spheres) are sorted by the cell of their centre, so that neighbours in
  // space are neighbours in memory; ids keep their identity for history and outputs.
  auto& st = state_;
  const std::size_t nb = st.body_count();
  sphere_order.clear();
  if (nb < 2) return;
  Vec3 lo = st.body_x[0], hi = st.body_x[0];
  for (const auto& x : st.body_x) {
    lo = lo.cwiseMin(x);
    hi = hi.cwiseMax(x);
  }
  const double h = 2.0 * scratch_.max_radius + model_.settings.skin;
  const auto nx = static_cast<std::uint64_t>((hi.x() - lo.x()) / h) + 1;
  const auto ny = static_cast<std::uint64_t>((hi.y() - lo.y()) / h) + 1;
  std::vector<std::uint64_t>& key = scratch_.rebuild.key;
  key.resize(nb);
  const long nbl = static_cast<long>(nb);
  const int team = team_size();
#pragma omp parallel for num_threads(team) if (team > 1) schedule(static)
  for (long b = 0; b < nbl; ++b) {
    const Vec3 c = (st.body_x[b] - lo) / h;
    key[b] = (static_cast<std::uint64_t>(c.z()) * ny + static_cast<std::uint64_t>(c.y())) * nx +
             static_cast<std::uint64_t>(c.x());
  }
  const bool keep = keep_rebuild_buffers();
  std::vector<std::uint32_t>& order = scratch_.rebuild.order;
  order.resize(nb);
  const std::uint64_t max_key = *std::max_element(key.begin(), key.end());
  if (max_key < 4 * static_cast<std::uint64_t>(nb) + 1024) {
    // Few cells per body (a bed): a counting sort by cell, stable, so the same order as the
    // sorts below at a fraction of their cost (50,000 grains: ~0.5 against ~3 ms).
    std::vector<std::uint32_t>& start = scratch_.rebuild.bucket_head;
    start.assign(static_cast<std::size_t>(max_key) + 2, 0);
    for (long b = 0; b < nbl; ++b) ++start[key[b] + 1];
    for (std::size_t c = 0; c + 1 < start.size(); ++c) start[c + 1] += start[c];
    for (long b = 0; b < nbl; ++b) order[start[key[b]]++] = static_cast<std::uint32_t>(b);
    empty_array(start, keep);
  } else if (max_key < (std::uint64_t(1) << 32)) {
    // Key and index in one word: a plain sort of those is the stable sort by key (ties in
    // index order), without the comparator's indirect loads.
    for (long b = 0; b < nbl; ++b) key[b] = (key[b] << 32) | static_cast<std::uint64_t>(b);
    std::sort(key.begin(), key.end());
    for (long b = 0; b < nbl; ++b) order[b] = static_cast<std::uint32_t>(key[b] & 0xffffffffu);
  } else {
    std::iota(order.begin(), order.end(), 0u);
    std::stable_sort(order.begin(), order.end(), [&](std::uint32_t a, std::uint32_t b) { return key[a] < key[b]; });
  }
  bool identity = true;
  for (std::size_t i = 0; i < nb && identity; ++i) identity = order[i] == i;
  if (identity) {
    empty_array(key, keep);
    empty_array(order, keep);
    return;
  }
  // Sphere order follows the new body order.
  sphere_order.reserve(st.sphere_count());
  for (std::uint32_t b : order) {
    for (std::uint32_t k = 0; k < st.body_sphere_count[b]; ++k) sphere_order.push_back(st.body_first_sphere[b] + k);
  }
  // Every body and sphere array, with the order it follows.
  auto for_each_array = [&](auto&& apply) {
    apply(st.body_x, order), apply(st.body_v, order), apply(st.body_w, order), apply(st.body_q, order);
    apply(st.body_force, order), apply(st.body_torque, order), apply(st.body_mass, order);
    apply(st.body_inertia, order), apply(st.body_sphere_count, order), apply(st.body_shape, order);
    apply(st.body_scale, order), apply(st.body_id, order);
    apply(st.sphere_x, sphere_order), apply(st.sphere_offset, sphere_order), apply(st.sphere_radius, sphere_order);
    apply(st.sphere_material, sphere_order), apply(st.sphere_id, sphere_order);
  };
  // Arrays beyond the caches are gathered through one scratch block in huge pages
  // (permute_gathered); those of a bed that fits in the caches are permuted in place by cycle
  // walks, one array per job, the jobs shared among the threads (each with its own flags): a
  // walk waits on memory, so two threads permute about twice as fast. The moves are the same
  // either way, whichever thread makes them.
  const std::size_t scratch_bytes = std::max(nb * sizeof(Quat), st.sphere_count() * sizeof(Vec3));
  if (scratch_bytes >= kHugePageBytes) {
    auto& scratch = scratch_.rebuild.permute;
    reserve_huge(scratch, scratch_bytes);
    scratch.resize(scratch_bytes);
    for_each_array([&](auto& v, const std::vector<std::uint32_t>& to_old) {
      permute_gathered(v, to_old, scratch.data(), team);
    });
    empty_array(scratch, keep);
  } else {
    std::vector<std::function<void(std::vector<bool>&)>> jobs;
    for_each_array([&](auto& v, const std::vector<std::uint32_t>& to_old) {
      jobs.emplace_back([&v, &to_old](std::vector<bool>& done) { permute(v, to_old, done); });
    });
    const long n_jobs = static_cast<long>(jobs.size());
#pragma omp parallel num_threads(team) if (team > 1)
    {
      std::vector<bool> done;
#pragma omp for schedule(dynamic, 1)
      for (long k = 0; k < n_jobs; ++k) jobs[k](done);
    }
  }
  std::uint32_t s = 0;
  for (std::size_t b = 0; b < nb; ++b) {
    st.body_first_sphere[b] = s;
    for (std::uint32_t k = 0; k < st.body_sphere_count[b]; ++k) st.sphere_body[s + k] = static_cast<std::uint32_t>(b);
    s += st.body_sphere_count[b];
  }
  empty_array(key, keep);  // not held through the rest of the rebuild
  empty_array(order, keep);
}

void DemWorld::rebuild_neighbours() {
  const auto started = std::chrono::steady_clock::now();
  const int team = team_size();
  auto& st = state_;
  auto& nl = st.neighbours;
  const double skin = model_.settings.skin;

  // 0. What the rebuild makes again or the next force pass overwrites is released first, so
  //    that its pages are not resident while the saved histories and cell lists are (the
  //    rebuild is the run's memory peak): loads (zeroed by every force pass; a rebuild comes
  //    between the drift, their last reader, and the next force pass), build positions and
  //    the derived per-body scratch.
  const std::size_t nb_before = st.body_count();
  // Kept (grains frozen, or a small bed) the working arrays and these capacities stay
  // (RebuildScratch).
  const bool keep = keep_rebuild_buffers();
  RebuildScratch& scratch = scratch_.rebuild;
  // Spheres of grains at rest since the last build (old order): the pairs among those that
  // stay frozen are taken from the old list below instead of searched again.
  std::vector<std::uint8_t>& was_still = scratch.was_still;
  was_still.clear();
  if (nl.valid && scratch_.frozen > 0 && scratch_.frozen_since_build.size() == nb_before &&
      std::find(scratch_.frozen_since_build.begin(), scratch_.frozen_since_build.end(), 1) != scratch_.frozen_since_build.end()) {
    was_still.assign(st.sphere_count(), 0);
    for (std::size_t b = 0; b < nb_before; ++b) {
      if (!scratch_.frozen_since_build[b]) continue;
      for (std::uint32_t k = 0; k < st.body_sphere_count[b]; ++k) was_still[st.body_first_sphere[b] + k] = 1;
    }
  }
  empty_array(st.body_force, keep);
  empty_array(st.body_torque, keep);
  empty_array(nl.position_at_build, keep);
  empty_array(scratch_.body_inv_inertia, keep);
  empty_array(scratch_.body_pairs, keep);  // derived from the new list (prepare_scratch)
  empty_array(scratch_.body_pair_start, keep);

  {  // the saved histories and the cell lists end with this block, before the arrays above come back
    // 1. Keep the history of live contacts: grain pairs by sphere index (mapped to the new order
    //    after the reorder, below), walls by persistent sphere id.
    struct SavedPair {
      std::uint32_t i, j;  // i < j once mapped to the new order; hist oriented from i to j
      Vec3 hist;
    };
    struct Saved {
      std::uint64_t key;
      Vec3 hist;
    };
    std::vector<SavedPair, HugePageAllocator<SavedPair>> saved;
    std::vector<Saved> saved_walls;
    if (nl.valid) {
      // Sphere ranges, one per thread: each counts its live pairs, then writes them at its
      // offset (the order of one serial walk).
      const long nsl = static_cast<long>(nl.pair_start.size()) - 1;
      std::vector<std::size_t> live(static_cast<std::size_t>(std::max(team, 1)) + 1, 0);
      std::vector<std::vector<Saved>> walls(live.size() - 1);
      const long ranges = for_thread_ranges(team, nsl, [&](long t, long first, long last) {
        std::size_t n = 0;
        for (std::uint32_t p = nl.pair_start[first]; p < nl.pair_start[last]; ++p) {
          n += nl.pair_history[p].tangential.isZero(0.0) ? 0 : 1;
        }
        live[t + 1] = n;
        for (long i = first; i < last; ++i) {
          for (std::uint32_t p = nl.wall_start[i]; p < nl.wall_start[i + 1]; ++p) {
            const Vec3& h = nl.wall_history[p].tangential;
            if (h.isZero(0.0)) continue;
            walls[t].push_back({(std::uint64_t(st.sphere_id[i]) << 16) | nl.wall_index[p], h});
          }
        }
      });
      for (long r = 0; r < ranges; ++r) live[r + 1] += live[r];
      saved.reserve(live[ranges]);
      advise_huge_pages(saved.data(), saved.capacity() * sizeof(SavedPair));
      saved.resize(live[ranges]);
#pragma omp parallel for num_threads(team) if (team > 1) schedule(static, 1)
      for (long r = 0; r < ranges; ++r) {
        std::size_t k = live[r];
        for (long i = nsl * r / ranges; i < nsl * (r + 1) / ranges; ++i) {
          for (std::uint32_t p = nl.pair_start[i]; p < nl.pair_start[i + 1]; ++p) {
            const Vec3& h = nl.pair_history[p].tangential;
            if (h.isZero(0.0)) continue;
            saved[k++] = {static_cast<std::uint32_t>(i), nl.pair_j[p], h};
          }
        }
      }
      for (long r = 0; r < ranges; ++r) saved_walls.insert(saved_walls.end(), walls[r].begin(), walls[r].end());
      std::sort(saved_walls.begin(), saved_walls.end(), [](const Saved& a, const Saved& b) { return a.key < b.key; });
    }
    const std::vector<SavedMesh> saved_mesh = save_mesh_history();
    // The pair histories (saved, and rewritten in full below) are freed first, to keep the
    // rebuild's peak down: the reorder's scratch and, with several threads, the search's second
    // copy of part of the pair indices take their room. They come back in huge pages, ~35x
    // cheaper to fault in than small ones (in small pages, one thread had kept them: faulting
    // them in again had cost more than it saved).
    if (!keep) decltype(nl.pair_history)().swap(nl.pair_history);

    // 2. Spatial order; the saved pairs follow it, sorted so that each sphere's come together
    //    in the order of its new (sorted) neighbour list and are found by one merge walk.
    std::vector<std::uint32_t>& new_to_old = scratch.new_to_old;
    {
      reorder_bodies(new_to_old);
      if (!new_to_old.empty() && !saved.empty()) {
        std::vector<std::uint32_t>& old_to_new = scratch.old_to_new;
        old_to_new.resize(new_to_old.size());
        for (std::size_t n = 0; n < new_to_old.size(); ++n) old_to_new[new_to_old[n]] = static_cast<std::uint32_t>(n);
        for (SavedPair& sp : saved) {
          sp.i = old_to_new[sp.i];
          sp.j = old_to_new[sp.j];
          if (sp.i > sp.j) {
            std::swap(sp.i, sp.j);
            sp.hist = -sp.hist;
          }
        }
        // Bucketed in place by i (a counting sort that swaps each pair into its bucket), then
        // each bucket, a few pairs, by j: linear where a comparison sort of all of them took
        // most of the history save.
        const std::size_t nsp = new_to_old.size();
        std::vector<std::uint32_t>& head = scratch.bucket_head;
        head.assign(nsp + 1, 0);
        for (const SavedPair& sp : saved) ++head[sp.i + 1];
        for (std::size_t n = 0; n < nsp; ++n) head[n + 1] += head[n];
        std::vector<std::uint32_t>& next = scratch.bucket_next;
        next.assign(head.begin(), head.end() - 1);
        for (std::size_t n = 0; n < nsp; ++n) {
          while (next[n] < head[n + 1]) {
            SavedPair& sp = saved[next[n]];
            if (sp.i == n) {
              ++next[n];
            } else {
              std::swap(sp, saved[next[sp.i]++]);
            }
          }
        }
        empty_array(next, keep);
        for (std::size_t n = 0; n < nsp; ++n) {
          for (std::uint32_t a = head[n] + 1; a < head[n + 1]; ++a) {
            const SavedPair key = saved[a];
            std::uint32_t b = a;
            for (; b > head[n] && saved[b - 1].j > key.j; --b) saved[b] = saved[b - 1];
            saved[b] = key;
          }
        }
        empty_array(head, keep);
        empty_array(old_to_new, keep);
      }
    }
    update_spheres();
    const std::size_t ns = st.sphere_count();
    mark_moving_grains();

    // 2b. Grains at rest since the last build that stay frozen now ("still"): they and their
    //     spheres are where the old list was built from, so a pair of two of them is in the new
    //     list exactly when it was in the old one. Those pairs are carried (new indices, sorted
    //     by i then j), for the spheres whose whole stencil holds still spheres only (step 4).
    std::vector<std::uint8_t>& still = scratch.still;
    still.clear();
    scratch.carried.resize(static_cast<std::size_t>(std::max(team, 1)));
    for (auto& part : scratch.carried) part.clear();
    std::vector<std::pair<std::uint32_t, std::uint32_t>>& carried = scratch.carried[0];
    if (!was_still.empty()) {
      std::vector<BodyKinematics> kin(model_.mesh_bodies.size());
      for (std::size_t b = 0; b < kin.size(); ++b) kin[b] = mesh_body_kinematics(b, st.time);
      std::vector<std::uint8_t> active_now;
      classify_bodies(st.sphere_x, kin, active_now);
      still.assign(ns, 0);
      std::vector<std::uint32_t>& old_to_new = scratch.old_to_new;
      old_to_new.resize(ns);
      for (std::size_t n = 0; n < ns; ++n) {
        const std::uint32_t old = new_to_old.empty() ? static_cast<std::uint32_t>(n) : new_to_old[n];
        old_to_new[old] = static_cast<std::uint32_t>(n);
        still[n] = was_still[old] && !active_now[st.sphere_body[n]] ? 1 : 0;
      }
      // Old rows in thread ranges, joined in order (the serial walk's order).
      auto& parts = scratch.carried;
      const long old_rows = static_cast<long>(nl.pair_start.size()) - 1;
      const long carried_ranges = for_thread_ranges(team, old_rows, [&](long t, long first, long last) {
        // Moved out and back, as the search's lists below (their headers share a cache line).
        std::vector<std::pair<std::uint32_t, std::uint32_t>> out = std::move(parts[static_cast<std::size_t>(t)]);
        out.reserve(nl.pair_start[last] - nl.pair_start[first]);
        for (long i = first; i < last; ++i) {
          const std::uint32_t in = old_to_new[i];
          if (!still[in]) continue;
          for (std::uint32_t p = nl.pair_start[i]; p < nl.pair_start[i + 1]; ++p) {
            const std::uint32_t jn = old_to_new[nl.pair_j[p]];
            if (still[jn]) out.emplace_back(in, jn);
          }
        }
        parts[static_cast<std::size_t>(t)] = std::move(out);
      });
      for (long t = 1; t < carried_ranges; ++t) {
        carried.insert(carried.end(), parts[t].begin(), parts[t].end());
        parts[t].clear();
      }
      // The stable sort by cell keeps the order of grains that did not move unless the grid
      // itself moved (a grain left the bed's bounding box): then the pairs are ordered again.
      bool ordered = true;
      for (std::size_t k = 0; k < carried.size() && ordered; ++k) {
        ordered = carried[k].first < carried[k].second && (k == 0 || carried[k - 1] < carried[k]);
      }
      if (!ordered) {
        for (auto& c : carried) {
          if (c.first > c.second) std::swap(c.first, c.second);
        }
        std::sort(carried.begin(), carried.end());
      }
    }

    // 3. Bin spheres into cells of size 2 r_max + skin (counting sort).
    Vec3 lo = Vec3::Constant(1e300), hi = Vec3::Constant(-1e300);
    for (const auto& x : st.sphere_x) {
      lo = lo.cwiseMin(x);
      hi = hi.cwiseMax(x);
    }
    if (ns == 0) lo = hi = Vec3::Zero();
    double h = 2.0 * scratch_.max_radius + skin;
    // A few stray grains far away must not blow up the grid: grow cells to cap their number.
    auto dims = [&](double hh) {
      return Eigen::Vector3<long>(static_cast<long>((hi.x() - lo.x()) / hh) + 1,
                                  static_cast<long>((hi.y() - lo.y()) / hh) + 1,
                                  static_cast<long>((hi.z() - lo.z()) / hh) + 1);
    };
    Eigen::Vector3<long> nc = dims(h);
    const double cap = 4.0 * static_cast<double>(ns) + 1000.0;
    while (static_cast<double>(nc.x()) * nc.y() * nc.z() > cap) {
      h *= 1.26;
      nc = dims(h);
    }
    const long ncell = nc.x() * nc.y() * nc.z();
    std::vector<std::uint32_t>& cell_of = scratch.cell_of;
    cell_of.resize(ns);
    // Cell lists live only for the rebuild (they would add ~20 B per grain to the run's memory),
    // unless kept (RebuildScratch).
    std::vector<std::uint32_t>& cell_start = scratch.cell_start;
    cell_start.assign(static_cast<std::size_t>(ncell) + 1, 0);
    {
      const long nsl_cells = static_cast<long>(ns);
#pragma omp parallel for num_threads(team) if (team > 1) schedule(static)
      for (long s = 0; s < nsl_cells; ++s) {
        const Vec3 c = (st.sphere_x[s] - lo) / h;
        const long cx = std::min<long>(static_cast<long>(c.x()), nc.x() - 1);
        const long cy = std::min<long>(static_cast<long>(c.y()), nc.y() - 1);
        const long cz = std::min<long>(static_cast<long>(c.z()), nc.z() - 1);
        cell_of[s] = static_cast<std::uint32_t>((cz * nc.y() + cy) * nc.x() + cx);
      }
    }
    for (std::size_t s = 0; s < ns; ++s) ++cell_start[cell_of[s] + 1];
    for (long c = 0; c < ncell; ++c) cell_start[c + 1] += cell_start[c];
    std::vector<std::uint32_t>& cell_spheres = scratch.cell_spheres;
    cell_spheres.resize(ns);
    {
      std::vector<std::uint32_t>& fill = scratch.cell_fill;
      fill.assign(cell_start.begin(), cell_start.end() - 1);
      for (std::size_t s = 0; s < ns; ++s) cell_spheres[fill[cell_of[s]]++] = static_cast<std::uint32_t>(s);
      empty_array(fill, keep);
    }

    // 4. Pairs (i < j, different bodies, gap < skin). When the cells hold ascending index
    //    ranges (spheres are stored in cell order, as reorder_bodies leaves one-sphere grains),
    //    every sphere of a lower cell has a lower index, so only the cell itself and the 13
    //    cells after it can hold partners j > i: half the stencil (for_candidate_runs).
    //    Otherwise all 27 cells, cell by cell (for_candidates).
    const bool cells_ordered = std::is_sorted(cell_spheres.begin(), cell_spheres.end());
    // Cells in order hold consecutive spheres (cell_spheres[k] = k), so the half stencil is five
    // runs of consecutive sphere indices: i's own row from i + 1 to the cell after it, the next
    // row of its layer, and three rows of the next layer, each three cells wide. Walked in that
    // order the candidates come out ascending, as the sort below would leave them.
    const Vec3* const sphere_x = st.sphere_x.data();
    const double* const sphere_radius = st.sphere_radius.data();
    const std::uint32_t* const sphere_body = st.sphere_body.data();
    auto for_candidate_runs = [&](std::uint32_t i, auto&& visit) {
      const std::uint32_t ci = cell_of[i];
      const long cx = ci % nc.x(), cy = (ci / nc.x()) % nc.y(), cz = ci / (nc.x() * nc.y());
      const Vec3 xi = sphere_x[i];
      const double ri = sphere_radius[i];
      const std::uint32_t bi = sphere_body[i];
      auto run = [&](std::uint32_t first, std::uint32_t last) {
        for (std::uint32_t j = first; j < last; ++j) {
          if (sphere_body[j] == bi) continue;
          const double cut = ri + sphere_radius[j] + skin;
          if ((sphere_x[j] - xi).squaredNorm() < cut * cut) visit(j);
        }
      };
      const long x_lo = std::max(cx - 1, 0L), x_hi = std::min(cx + 1, nc.x() - 1);
      auto row = [&](long y, long z, long from_x) {
        if (y < 0 || y >= nc.y() || z >= nc.z()) return;
        const long base = (z * nc.y() + y) * nc.x();
        run(cell_start[base + from_x], cell_start[base + x_hi + 1]);
      };
      run(i + 1, cell_start[(cz * nc.y() + cy) * nc.x() + x_hi + 1]);
      row(cy + 1, cz, x_lo);
      for (long dy = -1; dy <= 1; ++dy) row(cy + dy, cz + 1, x_lo);
    };
    auto for_candidates = [&](std::uint32_t i, auto&& visit) {
      const std::uint32_t ci = cell_of[i];
      const long cx = ci % nc.x(), cy = (ci / nc.x()) % nc.y(), cz = ci / (nc.x() * nc.y());
      const Vec3 xi = st.sphere_x[i];
      const double ri = st.sphere_radius[i];
      const std::uint32_t bi = st.sphere_body[i];
      for (long dz = -1; dz <= 1; ++dz) {
        const long z = cz + dz;
        if (z < 0 || z >= nc.z()) continue;
        for (long dy = -1; dy <= 1; ++dy) {
          const long y = cy + dy;
          if (y < 0 || y >= nc.y()) continue;
          for (long dx = -1; dx <= 1; ++dx) {
            const long x = cx + dx;
            if (x < 0 || x >= nc.x()) continue;
            const long c = (z * nc.y() + y) * nc.x() + x;
            for (std::uint32_t k = cell_start[c]; k < cell_start[c + 1]; ++k) {
              const std::uint32_t j = cell_spheres[k];
              if (j <= i || st.sphere_body[j] == bi) continue;
              const double cut = ri + st.sphere_radius[j] + skin;
              if ((st.sphere_x[j] - xi).squaredNorm() < cut * cut) visit(j);
            }
          }
        }
      }
    };
    // One search per sphere: each thread appends the sorted candidates of its contiguous range
    // to its own list (thread 0's is the old pair list's storage), the counts give the offsets,
    // and the other threads' lists are copied in after thread 0's. (Counting first and filling
    // second searched everything twice.)
    // A still sphere whose 27 cells hold still spheres only takes its carried row: every
    // partner it could have is still, so the search would find that row again. The cells with
    // a moving sphere are marked, then their 27-cell neighbourhoods (near_moving): one look-up
    // per sphere instead of 27.
    std::vector<std::uint8_t>& cell_moving = scratch.cell_moving;
    std::vector<std::uint8_t>& near_moving = scratch.near_moving;
    cell_moving.clear();
    near_moving.clear();
    if (!still.empty()) {
      cell_moving.assign(static_cast<std::size_t>(ncell), 0);
      near_moving.assign(static_cast<std::size_t>(ncell), 0);
      for (std::size_t s = 0; s < ns; ++s) {
        if (!still[s]) cell_moving[cell_of[s]] = 1;
      }
      for (long c = 0; c < ncell; ++c) {
        if (!cell_moving[static_cast<std::size_t>(c)]) continue;
        const long cx = c % nc.x(), cy = (c / nc.x()) % nc.y(), cz = c / (nc.x() * nc.y());
        for (long z = std::max(0L, cz - 1); z <= std::min(nc.z() - 1, cz + 1); ++z) {
          for (long y = std::max(0L, cy - 1); y <= std::min(nc.y() - 1, cy + 1); ++y) {
            for (long x = std::max(0L, cx - 1); x <= std::min(nc.x() - 1, cx + 1); ++x) {
              near_moving[static_cast<std::size_t>((z * nc.y() + y) * nc.x() + x)] = 1;
            }
          }
        }
      }
    }
    auto stencil_still = [&](std::uint32_t i) { return still[i] && !near_moving[cell_of[i]]; };
    // Per sphere: takes its carried row; and the running cost of the rows (a searched row costs
    // ~10 carried ones), so that the threads' ranges are of equal work, not of equal length.
    std::vector<std::uint8_t>& carry_row = scratch.carry_row;
    std::vector<double>& row_work = scratch.row_work;
    carry_row.clear();
    row_work.clear();
    if (!still.empty()) {
      carry_row.assign(ns, 0);
      row_work.assign(ns + 1, 0.0);
      const long nsl_still = static_cast<long>(ns);
#pragma omp parallel for num_threads(team) if (team > 1) schedule(static)
      for (long i = 0; i < nsl_still; ++i) carry_row[i] = stencil_still(static_cast<std::uint32_t>(i)) ? 1 : 0;
      for (std::size_t i = 0; i < ns; ++i) row_work[i + 1] = row_work[i] + (carry_row[i] ? 1.0 : 10.0);
    }
    const std::size_t old_pairs = nl.pair_j.size();
    nl.pair_start.assign(ns + 1, 0);
    const long nsl = static_cast<long>(ns);
    std::vector<std::vector<std::uint32_t>>& lists = scratch.lists;
    lists.resize(static_cast<std::size_t>(std::max(team, 1)));
    for (auto& list : lists) list.clear();
    std::vector<std::int64_t> carried_here(lists.size(), 0);
    lists[0].swap(nl.pair_j);
    lists[0].clear();
    const long ranges = for_thread_ranges(team, nsl, [&](long t, long first, long last) {
      // The thread's list is moved out and back: a vector in the shared array has its header
      // (the end pointer every push writes) on one cache line with the other threads'.
      std::vector<std::uint32_t> out = std::move(lists[static_cast<std::size_t>(t)]);
      if (t > 0) {
        // Sized from the old list's pairs per sphere, a sixteenth over: grown an eighth at a
        // time from nothing, it was copied (and faulted in) ~50 times per rebuild.
        const std::size_t expected = old_pairs * static_cast<std::size_t>(last - first) / std::max<std::size_t>(ns, 1);
        out.reserve(expected + expected / 16 + 1024);
      }
      std::int64_t carried_rows = 0;
      auto push = [&](std::uint32_t j) {
        // Grown by an eighth, not doubled: thread 0's list becomes the pair list.
        if (out.size() == out.capacity()) out.reserve(out.size() + out.size() / 8 + 1024);
        out.push_back(j);
      };
      auto row = std::lower_bound(carried.begin(), carried.end(), std::pair<std::uint32_t, std::uint32_t>(first, 0));
      for (long i = first; i < last; ++i) {
        const std::size_t begin = out.size();
        const auto ii = static_cast<std::uint32_t>(i);
        if (!carry_row.empty() && carry_row[ii]) {
          while (row != carried.end() && row->first < ii) ++row;
          for (; row != carried.end() && row->first == ii; ++row) push(row->second);
          ++carried_rows;
        } else {
          if (cells_ordered) {
            for_candidate_runs(ii, push);
          } else {
            for_candidates(ii, push);
            // Sorted j gives a memory-friendly access order and makes the list canonical.
            std::sort(out.begin() + static_cast<long>(begin), out.end());
          }
        }
        nl.pair_start[i + 1] = static_cast<std::uint32_t>(out.size() - begin);
      }
      lists[static_cast<std::size_t>(t)] = std::move(out);
      carried_here[static_cast<std::size_t>(t)] = carried_rows;
    }, row_work.empty() ? nullptr : &row_work);
    for (const std::int64_t c : carried_here) carried_rows_ += c;
    for (std::size_t i = 0; i < ns; ++i) nl.pair_start[i + 1] += nl.pair_start[i];
    const std::size_t npairs = nl.pair_start[ns];
    // Regrown with 10 % headroom, so that the pair count's small ups and downs between rebuilds
    // do not re-map (and fault in) the list each time; untouched headroom pages are not
    // resident. The history (freed above with several threads) is allocated again only now,
    // when the other threads' lists are gone.
    nl.pair_j.swap(lists[0]);
    if (npairs > nl.pair_j.capacity()) nl.pair_j.reserve(npairs + npairs / 10);
    for (long t = 1; t < ranges; ++t) {
      std::vector<std::uint32_t>& part = lists[static_cast<std::size_t>(t)];
      nl.pair_j.insert(nl.pair_j.end(), part.begin(), part.end());
      empty_array(part, keep);
    }
    // The cells have served: released before the history comes back, the rebuild's peak (at
    // 200,000 grains, ~13 B per grain less).
    empty_array(cell_of, keep);
    empty_array(cell_start, keep);
    empty_array(cell_spheres, keep);
    empty_array(cell_moving, keep);
    empty_array(near_moving, keep);
    if (npairs > nl.pair_history.capacity()) {
      // Fresh storage (always, unless the arrays are kept): faulted in as huge pages where it can
      // be, up to the pairs' end only (the headroom stays unmapped until used).
      decltype(nl.pair_history)().swap(nl.pair_history);
      nl.pair_history.reserve(npairs + npairs / 10);
      advise_huge_pages(nl.pair_history.data(), npairs * sizeof(ContactHistory));
    }
    nl.pair_history.assign(npairs, ContactHistory{});
    // The live contacts' histories, by one merge walk per range over the sorted saved pairs.
  #pragma omp parallel for num_threads(team) if (team > 1) schedule(static, 1)
    for (long r = 0; r < ranges; ++r) {
      const long first = nsl * r / ranges, last = nsl * (r + 1) / ranges;
      auto it = std::lower_bound(saved.begin(), saved.end(), static_cast<std::uint32_t>(first),
                                 [](const SavedPair& sp, std::uint32_t key) { return sp.i < key; });
      for (long i = first; i < last; ++i) {
        while (it != saved.end() && it->i < i) ++it;  // live contacts of earlier spheres now out of reach
        for (std::uint32_t q = nl.pair_start[i]; q < nl.pair_start[i + 1] && it != saved.end() && it->i == i; ++q) {
          const std::uint32_t j = nl.pair_j[q];
          while (it != saved.end() && it->i == i && it->j < j) ++it;
          if (it != saved.end() && it->i == i && it->j == j) nl.pair_history[q].tangential = (it++)->hist;
        }
      }
    }

    // 5. Wall candidates.
    //    Per thread range, joined in range order (thread 0 writes the lists themselves).
    nl.wall_start.assign(ns + 1, 0);
    nl.wall_index.clear();
    nl.wall_history.clear();
    {
      struct WallPart {
        std::vector<std::uint16_t> index;
        std::vector<ContactHistory> history;
      };
      std::vector<WallPart> parts(static_cast<std::size_t>(std::max(team, 1)));
      const long wall_ranges = for_thread_ranges(team, nsl, [&](long t, long first, long last) {
        std::vector<std::uint16_t>& index = t == 0 ? nl.wall_index : parts[t].index;
        std::vector<ContactHistory>& history = t == 0 ? nl.wall_history : parts[t].history;
        for (long s = first; s < last; ++s) {
          const std::size_t before = index.size();
          for (std::size_t w = 0; w < model_.walls.size(); ++w) {
            Vec3 n;
            const double d = model_.walls[w].distance(st.sphere_x[s], n);
            if (d < st.sphere_radius[s] + skin) {
              index.push_back(static_cast<std::uint16_t>(w));
              ContactHistory hist;
              const std::uint64_t key = (std::uint64_t(st.sphere_id[s]) << 16) | w;
              auto it = std::lower_bound(saved_walls.begin(), saved_walls.end(), key,
                                         [](const Saved& a, std::uint64_t k) { return a.key < k; });
              if (it != saved_walls.end() && it->key == key) hist.tangential = it->hist;
              history.push_back(hist);
            }
          }
          nl.wall_start[s + 1] = static_cast<std::uint32_t>(index.size() - before);  // counts, summed below
        }
      });
      for (long t = 1; t < wall_ranges; ++t) {
        nl.wall_index.insert(nl.wall_index.end(), parts[t].index.begin(), parts[t].index.end());
        nl.wall_history.insert(nl.wall_history.end(), parts[t].history.begin(), parts[t].history.end());
      }
      for (std::size_t s = 0; s < ns; ++s) nl.wall_start[s + 1] += nl.wall_start[s];
    }

    // 6. Mesh-body candidates from the positions now.
    build_mesh_entries(saved_mesh, st.sphere_x);
    if (!keep) scratch_.rebuild = RebuildScratch{};  // as the block's own arrays were
  }

  reserve_huge(nl.position_at_build, st.sphere_x.size());
  nl.position_at_build.assign(st.sphere_x.begin(), st.sphere_x.end());
  reserve_huge(st.body_force, nb_before);
  st.body_force.assign(nb_before, Vec3::Zero());
  reserve_huge(st.body_torque, nb_before);
  st.body_torque.assign(nb_before, Vec3::Zero());
  ++nl.builds;
  nl.valid = true;
  freeze_inactive();  // before the scratch: the force chunks weigh frozen grains by it
  scratch_.frozen_since_build.resize(scratch_.body_active.size());
  for (std::size_t b = 0; b < scratch_.body_active.size(); ++b) scratch_.frozen_since_build[b] = scratch_.body_active[b] ? 0 : 1;
  if (!keep_rebuild_buffers()) scratch_.rebuild = RebuildScratch{};
  prepare_scratch();
  rebuild_seconds_ += seconds_since(started);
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
          for (std::size_t b = 0; b < kin.size(); ++b) {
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

void DemWorld::prepare_scratch(bool bodies_changed) {
  // Derived from the neighbour list and the body order of the last rebuild. The per-sphere and
  // per-body maps run on the team: on a long bed at rest they are a walk over every grain at
  // every rebuild.
  const auto& st = state_;
  const auto& nl = st.neighbours;
  const int team = team_size();
  const std::size_t ns = st.sphere_count();
  const std::size_t nm = nl.mesh_body.size();
  const std::size_t nb = st.body_count();
  if (bodies_changed || scratch_.body_inv_inertia.size() != nb) {
    scratch_.body_inv_inertia.resize(nb);
    const long nbl = static_cast<long>(nb);
#pragma omp parallel for num_threads(team) if (team > 1) schedule(static)
    for (long b = 0; b < nbl; ++b) scratch_.body_inv_inertia[b] = 1.0 / st.body_inertia[b].minCoeff();
    scratch_.grain_material = st.sphere_material.empty() ? -1 : st.sphere_material[0];
    for (const std::int32_t m : st.sphere_material) {
      if (m != scratch_.grain_material) scratch_.grain_material = -1;
    }
  }
  scratch_.mesh_load_count.assign(nm, 0);
  scratch_.mesh_loads.resize(nm * kMeshSlots);
  scratch_.sphere_idle.assign(ns, 0);
  scratch_.active_bodies.clear();
  if (scratch_.frozen > 0) {
    scratch_.active_bodies.reserve(nb - scratch_.frozen);
    for (std::size_t b = 0; b < nb; ++b) {
      if (scratch_.body_active[b]) scratch_.active_bodies.push_back(static_cast<std::uint32_t>(b));
    }
    const long nsl = static_cast<long>(ns);
#pragma omp parallel for num_threads(team) if (team > 1) schedule(static)
    for (long i = 0; i < nsl; ++i) {
      if (scratch_.sphere_active[i] || nl.mesh_start[i + 1] != nl.mesh_start[i]) continue;
      bool idle = true;
      for (std::uint32_t p = nl.pair_start[i]; p < nl.pair_start[i + 1] && idle; ++p) idle = !scratch_.sphere_active[nl.pair_j[p]];
      scratch_.sphere_idle[i] = idle ? 1 : 0;
    }
  }
  scratch_.loaded_bodies.clear();
  scratch_.busy_spheres.clear();
  if (scratch_.frozen > 0) {
    std::vector<std::uint8_t> loaded(scratch_.body_active.begin(), scratch_.body_active.end());
    for (std::size_t i = 0; i < ns; ++i) {
      if (scratch_.sphere_idle[i]) continue;
      scratch_.busy_spheres.push_back(static_cast<std::uint32_t>(i));
      loaded[st.sphere_body[i]] = 1;
      for (std::uint32_t p = nl.pair_start[i]; p < nl.pair_start[i + 1]; ++p) loaded[st.sphere_body[nl.pair_j[p]]] = 1;
    }
    for (std::size_t b = 0; b < nb; ++b) {
      if (loaded[b]) scratch_.loaded_bodies.push_back(static_cast<std::uint32_t>(b));
    }
  }
  if (model_.settings.kernel == ForceKernel::fast) {
    if (bodies_changed) build_body_pairs();
    partition_chunks();
    scratch_.chunk_loaded.resize(scratch_.chunk_body.size());
    scratch_.chunk_busy.resize(scratch_.chunk_body.size());
    for (std::size_t c = 0; c < scratch_.chunk_body.size(); ++c) {
      scratch_.chunk_loaded[c] = static_cast<std::uint32_t>(
          std::lower_bound(scratch_.loaded_bodies.begin(), scratch_.loaded_bodies.end(), scratch_.chunk_body[c]) - scratch_.loaded_bodies.begin());
      const std::uint32_t first_sphere = scratch_.chunk_body[c] < nb ? st.body_first_sphere[scratch_.chunk_body[c]]
                                                              : static_cast<std::uint32_t>(ns);
      scratch_.chunk_busy[c] = static_cast<std::uint32_t>(
          std::lower_bound(scratch_.busy_spheres.begin(), scratch_.busy_spheres.end(), first_sphere) - scratch_.busy_spheres.begin());
    }
    return;
  }
  // Reference kernel: the reverse index (for each sphere, the pairs in which it is j,
  // ascending) and the per-contact result slots.
  const std::size_t npairs = nl.pair_j.size();
  scratch_.rev_start.assign(ns + 1, 0);
  for (std::uint32_t j : nl.pair_j) ++scratch_.rev_start[j + 1];
  for (std::size_t s = 0; s < ns; ++s) scratch_.rev_start[s + 1] += scratch_.rev_start[s];
  scratch_.rev_pair.resize(npairs);
  {
    std::vector<std::uint32_t> fill(scratch_.rev_start.begin(), scratch_.rev_start.end() - 1);
    for (std::size_t i = 0; i < ns; ++i) {
      for (std::uint32_t p = nl.pair_start[i]; p < nl.pair_start[i + 1]; ++p) scratch_.rev_pair[fill[nl.pair_j[p]]++] = p;
    }
  }
  scratch_.pair_force.resize(npairs);
  scratch_.pair_torque_i.resize(npairs);
  scratch_.pair_torque_j.resize(npairs);
  scratch_.wall_force.resize(nl.wall_index.size());
  scratch_.wall_torque.resize(nl.wall_index.size());
  scratch_.sphere_force.resize(ns);
  scratch_.sphere_torque.resize(ns);
  scratch_.mesh_force.resize(nm);
  scratch_.mesh_torque.resize(nm);
}

void DemWorld::build_body_pairs() {
  const auto& st = state_;
  const auto& nl = st.neighbours;
  const std::size_t nb = st.body_count();
  scratch_.body_pair_start.clear();
  scratch_.body_pairs.clear();
  scratch_.body_pairs_held = false;
  // Frozen grains keep the sphere rows (their pairs among frozen grains are skipped pair by pair).
  if (scratch_.all_spheres || nb == 0 || scratch_.frozen > 0) return;
  for (std::size_t b = 0; b < nb; ++b) {
    if (st.body_sphere_count[b] > 2) return;
  }
  const int team = team_size();
  const long nbl = static_cast<long>(nb);
  // Each body's (at most two) sphere rows are sorted by partner sphere, so by partner body:
  // one merge walk per body groups them, counting first and filling after at the offsets.
  auto walk = [&](std::uint32_t a, auto&& emit) {
    const std::uint32_t first = st.body_first_sphere[a];
    const std::uint32_t rows = st.body_sphere_count[a];
    std::uint32_t p[2] = {nl.pair_start[first], rows > 1 ? nl.pair_start[first + 1] : 0};
    const std::uint32_t end[2] = {nl.pair_start[first + 1], rows > 1 ? nl.pair_start[first + 2] : 0};
    while (p[0] < end[0] || p[1] < end[1]) {
      std::uint32_t b = std::numeric_limits<std::uint32_t>::max();
      for (int r = 0; r < 2; ++r) {
        if (p[r] < end[r]) b = std::min(b, st.sphere_body[nl.pair_j[p[r]]]);
      }
      BodyPair rec{first, st.body_first_sphere[b], {0, 0}, 0, 0};
      bool later = b > a;
      for (std::uint32_t r = 0; r < 2; ++r) {
        for (; p[r] < end[r] && st.sphere_body[nl.pair_j[p[r]]] == b; ++p[r]) {
          const std::uint32_t t = nl.pair_j[p[r]] - st.body_first_sphere[b];
          const std::uint32_t k = 2 * r + t;
          later = later && t < 2 && !(rec.present & (1u << k)) &&
                  (t == 0 || !(rec.present & (1u << (2 * r))) || p[r] == rec.row_pair[r] + 1);  // BodyPair::pair
          if (!later) break;
          if (!(rec.present & (3u << (2 * r)))) rec.row_pair[r] = p[r];  // the row's first candidate
          rec.present |= static_cast<std::uint8_t>(1u << k);
        }
      }
      if (!later) return false;
      emit(rec);
    }
    return true;
  };
  // Counted first, then written at each body's offset: freed at every rebuild, the records
  // come back in huge pages (a small page fault costs ~10 us on the bench VM, ~1,000 of them).
  std::vector<std::uint32_t> start(nb + 1, 0);
  int usable = 1;
#pragma omp parallel for num_threads(team) if (team > 1) schedule(static) reduction(min : usable)
  for (long a = 0; a < nbl; ++a) {
    std::uint32_t n = 0;
    if (!walk(static_cast<std::uint32_t>(a), [&](const BodyPair&) { ++n; })) usable = 0;
    start[a + 1] = n;
  }
  // Every pair of the list must go from a body to a later one (the list's order follows the
  // bodies'); otherwise the force pass keeps to the sphere rows.
  if (!usable) return;
  for (std::size_t a = 0; a < nb; ++a) start[a + 1] += start[a];
  if (start[nb] > scratch_.body_pairs.capacity()) {
    decltype(scratch_.body_pairs)().swap(scratch_.body_pairs);
    scratch_.body_pairs.reserve(start[nb] + start[nb] / 10);
    advise_huge_pages(scratch_.body_pairs.data(), start[nb] * sizeof(BodyPair));
  }
  scratch_.body_pairs.resize(start[nb]);
#pragma omp parallel for num_threads(team) if (team > 1) schedule(static)
  for (long a = 0; a < nbl; ++a) {
    BodyPair* out = scratch_.body_pairs.data() + start[a];
    walk(static_cast<std::uint32_t>(a), [&](const BodyPair& rec) { *out++ = rec; });
  }
  scratch_.body_pair_start = std::move(start);
  refresh_body_pair_held();  // the touched bits from the histories the rebuild carried over
}

void DemWorld::refresh_body_pair_held() {
  const auto& history = state_.neighbours.pair_history;
  for (BodyPair& rec : scratch_.body_pairs) {
    rec.held = 0;
    for (std::uint32_t k = 0; k < 4; ++k) {
      if ((rec.present & (1u << k)) && !history[rec.pair(k)].tangential.isZero(0.0)) {
        rec.held |= static_cast<std::uint8_t>(1u << k);
      }
    }
  }
  scratch_.body_pairs_held = true;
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
  for (std::size_t p = 0; p < nl.mesh_body.size(); ++p) {
    BodyLoadAccumulator& acc = body_loads_[nl.mesh_body[p]].loads;
    for (std::uint32_t c = 0; c < scratch_.mesh_load_count[p]; ++c) acc.add(scratch_.mesh_loads[p * kMeshSlots + c]);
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
  const bool rolling = model_.settings.rolling == RollingModel::constant_torque;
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
    const ContactResult r = rolling ? hertz_mindlin<RollingModel::constant_torque>(pp, k, hist)
                                    : hertz_mindlin<RollingModel::none>(pp, k, hist);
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
  const ContactResult r = model_.settings.rolling == RollingModel::constant_torque
                              ? hertz_mindlin<RollingModel::constant_torque>(pp, k, nl.wall_history[p])
                              : hertz_mindlin<RollingModel::none>(pp, k, nl.wall_history[p]);
  force = r.force_on_i;
  torque = li.cross(r.force_on_i) + k.lever_i * r.rolling_on_i;
}

void DemWorld::partition_chunks() {
  // Contiguous body ranges of about equal work (pairs, walls, mesh entries): one for one thread,
  // kForceChunksPerThread per thread of DemSettings::threads otherwise; fixed by the neighbour
  // list alone, so results depend on the thread count setting but not on how many threads
  // OpenMP actually provides.
  const auto& st = state_;
  const auto& nl = st.neighbours;
  const std::size_t nb = st.body_count();
  const auto threads = static_cast<std::size_t>(std::max(1, model_.settings.threads));
  const std::size_t chunks = threads > 1 ? threads * kForceChunksPerThread : 1;
  const int team = team_size();
  scratch_.chunk_body.assign(chunks + 1, static_cast<std::uint32_t>(nb));
  scratch_.chunk_body[0] = 0;
  if (chunks > 1) {
    // Cost in candidate pairs: a pair touching at the build positions counts 1 + 2 (it goes
    // through the law; with the screw in the 50k bed, 1 + 0 left the lower chunks 20-30 % slower
    // than the upper, 1 + 2 balanced them within 1 %; neutral on the bed alone and on bispheres).
    // The build positions, not the current ones: a restart must find the same chunks.
    // Per body on the team, summed in body order after (the same sums as one walk: every
    // term is a small multiple of 1/2, exact in double).
    const Vec3* const x_build = nl.position_at_build.data();
    std::vector<double>& cost = scratch_.rebuild.chunk_cost;  // kept as the rebuild's arrays are
    cost.assign(nb + 1, 0.0);
    const long nbl = static_cast<long>(nb);
#pragma omp parallel for num_threads(team) if (team > 1) schedule(static)
    for (long b = 0; b < nbl; ++b) {
      double c = 0;
      for (std::uint32_t k = 0; k < st.body_sphere_count[b]; ++k) {
        const std::uint32_t s = st.body_first_sphere[b] + k;
        c += 1.0;
        if (scratch_.sphere_idle[s]) continue;  // skipped by the force pass
        c += (nl.pair_start[s + 1] - nl.pair_start[s]) + 0.5 * (nl.wall_start[s + 1] - nl.wall_start[s]) +
             8.0 * (nl.mesh_start[s + 1] - nl.mesh_start[s]);
        const Vec3 xs = x_build[s];
        const double rs = st.sphere_radius[s];
        for (std::uint32_t p = nl.pair_start[s]; p < nl.pair_start[s + 1]; ++p) {
          const std::uint32_t j = nl.pair_j[p];
          const double reach = rs + st.sphere_radius[j];
          c += (x_build[j] - xs).squaredNorm() < reach * reach ? 2.0 : 0.0;
        }
      }
      cost[b + 1] = c;
    }
    for (std::size_t b = 0; b < nb; ++b) cost[b + 1] += cost[b];
    for (std::size_t c = 1; c < chunks; ++c) {
      const double target = cost[nb] * static_cast<double>(c) / static_cast<double>(chunks);
      const auto it = std::lower_bound(cost.begin(), cost.end(), target);
      scratch_.chunk_body[c] = std::max(scratch_.chunk_body[c - 1], static_cast<std::uint32_t>(it - cost.begin()));
    }
    empty_array(cost, keep_rebuild_buffers());
  }
  scratch_.spill_force.resize(chunks);
  scratch_.spill_torque.resize(chunks);
  scratch_.chunk_scan.resize(chunks);
  scratch_.chunk_contacts.resize(chunks);
  while (scratch_.chunk_batch.size() < chunks) scratch_.chunk_batch.push_back(std::make_unique<ContactBatch>());
  while (scratch_.chunk_wall_batch.size() < chunks) scratch_.chunk_wall_batch.push_back(std::make_unique<ContactBatch>());
  scratch_.reserve_clump_blocks(chunks);
  const long nchunks = static_cast<long>(chunks);
#pragma omp parallel for num_threads(team) if (team > 1) schedule(dynamic, 1)
  for (long c = 0; c < nchunks; ++c) {
    const std::uint32_t end = scratch_.chunk_body[c + 1];
    std::uint32_t last = 0;  // one past the highest body this chunk's pairs reach beyond its end
    for (std::uint32_t b = scratch_.chunk_body[c]; b < end; ++b) {
      for (std::uint32_t k = 0; k < st.body_sphere_count[b]; ++k) {
        const std::uint32_t s = st.body_first_sphere[b] + k;
        for (std::uint32_t p = nl.pair_start[s]; p < nl.pair_start[s + 1]; ++p) {
          const std::uint32_t bj = st.sphere_body[nl.pair_j[p]];
          if (bj >= end) last = std::max(last, bj + 1 - end);
        }
      }
    }
    scratch_.spill_force[c].assign(last, Vec3::Zero());
    scratch_.spill_torque[c].assign(last, Vec3::Zero());
  }
}

bool DemWorld::prefetch_partners() const {
  switch (model_.settings.prefetch) {
    case PartnerPrefetch::on: return true;
    case PartnerPrefetch::off: return false;
    case PartnerPrefetch::automatic: break;
  }
  return state_.sphere_count() >= kPrefetchFromSpheres;
}

template <bool Spheres, RollingModel Rolling, bool Prefetch>
void DemWorld::force_chunk(std::size_t chunk, std::vector<MeshContact>& contacts, ForceScan& scan) {
  auto& st = state_;
  auto& nl = st.neighbours;
  const double dt = model_.settings.time_step;
  const std::uint32_t b_begin = scratch_.chunk_body[chunk], b_end = scratch_.chunk_body[chunk + 1];
  if (b_begin == b_end) return;
  const std::uint32_t s_begin = st.body_first_sphere[b_begin];
  const std::uint32_t s_end = st.body_first_sphere[b_end - 1] + st.body_sphere_count[b_end - 1];
  Vec3* const force = st.body_force.data();
  Vec3* const torque = st.body_torque.data();
  Vec3* const spill_f = scratch_.spill_force[chunk].data();
  Vec3* const spill_t = scratch_.spill_torque[chunk].data();
  if (scratch_.frozen > 0) {
    // The other bodies' loads are zero and stay so (scratch_.loaded_bodies).
    for (std::uint32_t k = scratch_.chunk_loaded[chunk]; k < scratch_.chunk_loaded[chunk + 1]; ++k) {
      force[scratch_.loaded_bodies[k]].setZero();
      torque[scratch_.loaded_bodies[k]].setZero();
    }
    // Only loaded bodies take loads from this chunk: their spill entries are the only ones a
    // step writes, so the only ones to clear (a long bed's spill spans thousands of frozen
    // bodies). An entry left from before the loaded set last changed is never read
    // (finish_chunk adds the loaded bodies' entries only).
    const std::uint32_t last = b_end + static_cast<std::uint32_t>(scratch_.spill_force[chunk].size());
    for (std::size_t k = scratch_.chunk_loaded[chunk + 1]; k < scratch_.loaded_bodies.size() && scratch_.loaded_bodies[k] < last; ++k) {
      spill_f[scratch_.loaded_bodies[k] - b_end].setZero();
      spill_t[scratch_.loaded_bodies[k] - b_end].setZero();
    }
  } else {
    std::fill(force + b_begin, force + b_end, Vec3::Zero());
    std::fill(torque + b_begin, torque + b_end, Vec3::Zero());
    std::fill(scratch_.spill_force[chunk].begin(), scratch_.spill_force[chunk].end(), Vec3::Zero());
    std::fill(scratch_.spill_torque[chunk].begin(), scratch_.spill_torque[chunk].end(), Vec3::Zero());
  }
  const bool any_frozen = scratch_.frozen > 0;
  const std::uint8_t* const active = scratch_.sphere_active.data();
  const Vec3* const sx = st.sphere_x.data();
  const double* const sr = st.sphere_radius.data();
  const Vec3* const bv = st.body_v.data();
  const Vec3* const bw = st.body_w.data();
  const double* const bm = st.body_mass.data();
  const double* const inv_inertia = scratch_.body_inv_inertia.data();
  const PartnerArrays partner{sr, st.sphere_material.data(), bm, inv_inertia, bv, bw};

  // Touching grain pairs are collected into a batch and evaluated together by the vectorised
  // law (contact_batch.hpp); walls and meshes, a few per grain, are evaluated one by one.
  ContactBatch& batch = *scratch_.chunk_batch[chunk];
  constexpr bool kRolling = Rolling == RollingModel::constant_torque;
  // Raw pointers, so the compiler need not reload them after every store into the batch.
  const std::uint32_t* const pair_start = nl.pair_start.data();
  const std::uint32_t* const pair_j = nl.pair_j.data();
  ContactHistory* const history = nl.pair_history.data();
  const std::uint32_t* const sphere_body = st.sphere_body.data();
  const std::int32_t* const material = st.sphere_material.data();
  const Vec3* const bx = st.body_x.data();
  const PairParams* const pair_table = model_.pair_table.data();
  const std::size_t n_materials = model_.materials.size();
  std::size_t nk = 0;  // contacts in the batch
  // The chunk's last pair (the prefetch look-ahead stops there); unused when it has none.
  const std::uint32_t p_last = std::max(pair_start[s_end], 1u) - 1;
  // All grains of one material (the common case): the pair parameters are written into
  // every slot once here instead of once per pair.
  const bool uniform = scratch_.grain_material >= 0;
  if (uniform) {
    const PairParams& pp = model_.pair(scratch_.grain_material, scratch_.grain_material);
    std::fill_n(batch.e_star, kContactBatch, pp.e_star);
    std::fill_n(batch.g_star, kContactBatch, pp.g_star);
    std::fill_n(batch.damping, kContactBatch, pp.damping_factor);
    std::fill_n(batch.friction, kContactBatch, pp.friction);
    std::fill_n(batch.rolling, kContactBatch, pp.rolling_friction);
  }
  auto flush = [&]() {
    batch.size = nk;
    hertz_mindlin_batch<!Spheres, kRolling>(batch, dt);
    for (std::size_t k = 0; k < nk; ++k) {
      history[batch.pair[k]].tangential = Vec3(batch.hx[k], batch.hy[k], batch.hz[k]);
      const Vec3 f(batch.fx[k], batch.fy[k], batch.fz[k]);
      const std::uint32_t bi = batch.body_i[k], bj = batch.body_j[k];
      force[bi] += f;
      torque[bi] += Vec3(batch.tix[k], batch.tiy[k], batch.tiz[k]);
      const Vec3 tj(batch.tjx[k], batch.tjy[k], batch.tjz[k]);
      if (bj < b_end) {
        force[bj] -= f;
        torque[bj] += tj;
      } else {
        spill_f[bj - b_end] -= f;
        spill_t[bj - b_end] += tj;
      }
      scan.note_ratio(batch.overlap_ratio[k], batch.sphere_i[k]);
    }
    nk = 0;
  };
  // Walls go through the same law: a wall is a sphere of zero radius at the contact point
  // with infinite mass and no spin (r_j = m_j = 0 select R* = R_i, m* = m_i in the kernel).
  ContactBatch& walls = *scratch_.chunk_wall_batch[chunk];
  ContactHistory* const wall_history = nl.wall_history.data();
  const std::uint32_t* const wall_start = nl.wall_start.data();
  const std::uint16_t* const wall_index = nl.wall_index.data();
  const Wall* const wall_list = model_.walls.data();
  std::size_t nw = 0;  // contacts in the wall batch
  std::fill_n(walls.rj, kContactBatch, 0.0);
  std::fill_n(walls.mj, kContactBatch, 0.0);
  std::fill_n(walls.inv_ij, kContactBatch, 0.0);
  std::fill_n(walls.wjx, kContactBatch, 0.0);
  std::fill_n(walls.wjy, kContactBatch, 0.0);
  std::fill_n(walls.wjz, kContactBatch, 0.0);
  if constexpr (!Spheres) {
    std::fill_n(walls.ojx, kContactBatch, 0.0);
    std::fill_n(walls.ojy, kContactBatch, 0.0);
    std::fill_n(walls.ojz, kContactBatch, 0.0);
  }
  auto flush_walls = [&]() {
    walls.size = nw;
    hertz_mindlin_batch<!Spheres, kRolling>(walls, dt);
    for (std::size_t k = 0; k < nw; ++k) {
      wall_history[walls.pair[k]].tangential = Vec3(walls.hx[k], walls.hy[k], walls.hz[k]);
      const std::uint32_t bi = walls.body_i[k];
      force[bi] += Vec3(walls.fx[k], walls.fy[k], walls.fz[k]);
      torque[bi] += Vec3(walls.tix[k], walls.tiy[k], walls.tiz[k]);
      scan.note_ratio(walls.overlap_ratio[k], walls.sphere_i[k]);
    }
    nw = 0;
  };

  // Bispheres (grains of one or two spheres) without frozen grains: the grain pairs by body
  // pair (scratch_.body_pairs). The two bodies' spheres are contiguous, so a pair's four sphere
  // distances come without a gather of the partner, and the histories are read only for
  // the sphere pairs that touch (or touched at the last pass, to be cleared).
  const bool by_body_pair = !Spheres && !any_frozen && !scratch_.body_pair_start.empty();
  if constexpr (!Spheres) {
    if (by_body_pair) {
      const std::uint32_t* const row_start = scratch_.body_pair_start.data();
      BodyPair* const records = scratch_.body_pairs.data();
      const std::uint32_t last_sphere = static_cast<std::uint32_t>(st.sphere_count() - 1);
      const std::uint32_t row_last = std::max(row_start[b_end], 1u) - 1;  // the chunk's last record
      // The chunk's records in one run across bodies, a block at a time, in two passes as for
      // the sphere rows: a branch-free one picks the touching sphere pairs, then the batch is
      // filled from those (a loop per body, ~4 records, missed its exit at every body).
      constexpr std::uint32_t kRecordsPerBlock = 16;
      std::uint32_t touching_slot[4 * kRecordsPerBlock + 3];  // record << 2 | slot, room for a last write of four
      const std::uint32_t r_chunk_end = row_start[b_end];
      for (std::uint32_t r_block = row_start[b_begin]; r_block < r_chunk_end; r_block += kRecordsPerBlock) {
        const std::uint32_t r_stop = std::min(r_chunk_end, r_block + kRecordsPerBlock);
        std::uint32_t n_touching = 0;
        for (std::uint32_t r = r_block; r < r_stop; ++r) {
          BodyPair& rec = records[r];
          {
            // The histories a few pairs ahead: they are read only where a pair touches, out of
            // stream order, and each would otherwise be a wait on memory.
            const BodyPair& ahead = records[std::min(r + kPrefetchBodyPairsAhead, row_last)];
            __builtin_prefetch(history + ahead.row_pair[0], 1);
            __builtin_prefetch(history + ahead.row_pair[1], 1);
            if constexpr (Prefetch) {
              // Beds beyond the caches (as the sphere rows' partner prefetch): the partner's
              // positions and radii, which the test reads first.
              __builtin_prefetch(sx + ahead.partner_sphere);
              __builtin_prefetch(sr + ahead.partner_sphere);
            }
          }
          const std::uint32_t fa = rec.row_sphere, fb = rec.partner_sphere;
          const std::uint32_t fa1 = std::min(fa + 1, last_sphere), fb1 = std::min(fb + 1, last_sphere);  // read only where present
          // The four sphere pairs in one vector (slot k: row sphere k / 2, partner sphere k % 2).
          // Read in place: Vec3 copies went through the stack (a 16-byte store, then 8-byte loads).
          const double* const xa0 = sx[fa].data();
          const double* const xa1 = sx[fa1].data();
          const double* const xb0 = sx[fb].data();
          const double* const xb1 = sx[fb1].data();
          const double ra0 = sr[fa], ra1 = sr[fa1], rb0 = sr[fb], rb1 = sr[fb1];
          const Lanes4 dx = Lanes4{xb0[0], xb1[0], xb0[0], xb1[0]} - Lanes4{xa0[0], xa0[0], xa1[0], xa1[0]};
          const Lanes4 dy = Lanes4{xb0[1], xb1[1], xb0[1], xb1[1]} - Lanes4{xa0[1], xa0[1], xa1[1], xa1[1]};
          const Lanes4 dz = Lanes4{xb0[2], xb1[2], xb0[2], xb1[2]} - Lanes4{xa0[2], xa0[2], xa1[2], xa1[2]};
          const Lanes4 rs = Lanes4{rb0, rb1, rb0, rb1} + Lanes4{ra0, ra0, ra1, ra1};
          const unsigned touch = lane_bits((dx * dx + dy * dy) + dz * dz < rs * rs) & rec.present;  // Eigen's order
          const unsigned parted = rec.held & ~touch;
          if (parted != 0) {
            // A pair out of touch has no history: cleared where it just parted (rare).
            for (unsigned q = parted; q != 0; q &= q - 1) history[rec.pair(static_cast<unsigned>(__builtin_ctz(q)))].tangential = Vec3::Zero();
          }
          rec.held = static_cast<std::uint8_t>(touch);
          // The touching slots appended at once: four entries written, popcount(touch) kept.
          const SlotLanes slots = SlotLanes{r << 2, r << 2, r << 2, r << 2} | kTouchingSlots[touch];
          std::memcpy(touching_slot + n_touching, &slots, sizeof slots);
          n_touching += static_cast<std::uint32_t>(__builtin_popcount(touch));
        }
        for (std::uint32_t t = 0; t < n_touching; ++t) {
          const std::uint32_t r = touching_slot[t] >> 2, k = touching_slot[t] & 3u;
          const BodyPair& rec = records[r];
          const std::uint32_t i = rec.row_sphere + (k >> 1), j = rec.partner_sphere + (k & 1u);
          const std::uint32_t a = sphere_body[i], bj = sphere_body[j];
          const std::uint32_t p = rec.pair(k);
          const Vec3 xi = sx[i], xj = sx[j];
          const double dx = xj.x() - xi.x(), dy = xj.y() - xi.y(), dz = xj.z() - xi.z();
          fill_grain_slot(batch, nk, p, i, a, j, bj, dx, dy, dz, (dx * dx + dy * dy) + dz * dz, sr[i], bm[a],
                          inv_inertia[a], bv[a].x(), bv[a].y(), bv[a].z(), bw[a].x(), bw[a].y(), bw[a].z(),
                          history[p].tangential, partner,
                          uniform ? nullptr : pair_table + static_cast<std::size_t>(material[i]) * n_materials);
          fill_lever_arms(batch, nk, xi - bx[a], xj - bx[bj]);
          if (++nk == kContactBatch) flush();
        }
      }
    }
  }

  // With frozen grains only the spheres that are not idle (frozen among frozen: no load, no
  // history change), from the list; otherwise every sphere of the chunk.
  const std::uint32_t* const busy = scratch_.busy_spheres.data();
  const std::uint32_t q_begin = any_frozen ? scratch_.chunk_busy[chunk] : s_begin;
  const std::uint32_t q_end = any_frozen ? scratch_.chunk_busy[chunk + 1] : s_end;
  for (std::uint32_t q = q_begin; q < q_end; ++q) {
    const std::uint32_t i = any_frozen ? busy[q] : q;
    const Vec3 xi = sx[i];
    const double ri = sr[i];
    const std::uint32_t bi = Spheres ? i : sphere_body[i];
    const int mi = material[i];
    const bool i_frozen = any_frozen && !active[i];
    const double vix = bv[bi].x(), viy = bv[bi].y(), viz = bv[bi].z();  // scalars: see fill_grain_slot
    const double wix = bw[bi].x(), wiy = bw[bi].y(), wiz = bw[bi].z();
    const double mbi = bm[bi], inv_ii = inv_inertia[bi];
    const Vec3 oi = Spheres ? Vec3::Zero() : Vec3(xi - bx[bi]);
    const PairParams* const params_i = pair_table + static_cast<std::size_t>(mi) * n_materials;
    const std::uint32_t p_end = pair_start[i + 1];
    const PairParams* const slot_params = uniform ? nullptr : params_i;
    // Batch slot k for pair p (sphere j of body bj, d = x_j - x_i) with tangential history h.
    auto fill_slot = [&](std::size_t k, std::uint32_t p, std::uint32_t j, std::uint32_t bj, double dx, double dy,
                         double dz, double dist2, const Vec3& h) {
      fill_grain_slot(batch, k, p, i, bi, j, bj, dx, dy, dz, dist2, ri, mbi, inv_ii, vix, viy, viz, wix, wiy, wiz, h, partner,
                      slot_params);
    };
    if constexpr (!Spheres) {
      // Clump spheres (unless the body pairs above took them): most candidates do not touch (the partner grain's other sphere does).
      // A branch on contact would be mispredicted often and filling every slot costs more, so
      // one branch-free pass over up to a batch of candidates picks the touching ones (and
      // clears the histories: a pair out of touch has none), and a second fills the batch.
      std::uint32_t touching_pair[kContactBatch];
      Vec3 touching_history[kContactBatch];
      for (std::uint32_t p_block = by_body_pair ? p_end : pair_start[i]; p_block < p_end; p_block += kContactBatch) {
        const std::uint32_t p_stop = std::min<std::uint32_t>(p_end, p_block + kContactBatch);
        std::uint32_t n_touching = 0;
        for (std::uint32_t p = p_block; p < p_stop; ++p) {
          const std::uint32_t j = pair_j[p];
          if constexpr (Prefetch) {
            // The candidate a few pairs ahead (as for spheres, below).
            const std::uint32_t ja = pair_j[std::min(p + kPrefetchPairsAhead, p_last)];
            __builtin_prefetch(sx + ja);
            __builtin_prefetch(sr + ja);
            __builtin_prefetch(sphere_body + ja);
          }
          const double rs = ri + sr[j];
          const bool skip = i_frozen && !active[j];  // neither moves: history kept, no load
          const bool touch = (sx[j] - xi).squaredNorm() < rs * rs && !skip;
          touching_pair[n_touching] = p;
          touching_history[n_touching] = history[p].tangential;
          if (!skip) history[p].tangential = Vec3::Zero();  // a touching pair's comes back at the flush
          n_touching += touch ? 1 : 0;
        }
        for (std::uint32_t t = 0; t < n_touching; ++t) {
          const std::uint32_t p = touching_pair[t];
          const std::uint32_t j = pair_j[p];
          const Vec3 xj = sx[j];
          const Vec3 d = xj - xi;
          const std::uint32_t bj = sphere_body[j];
          fill_slot(nk, p, j, bj, d.x(), d.y(), d.z(), d.squaredNorm(), touching_history[t]);
          fill_lever_arms(batch, nk, oi, xj - bx[bj]);
          if (++nk == kContactBatch) flush();
        }
      }
    } else {
      for (std::uint32_t p = pair_start[i]; p < p_end; ++p) {
        const std::uint32_t j = pair_j[p];
        if constexpr (Prefetch) {
          // The partner a few pairs ahead: its lines in the six arrays the pair reads and the
          // two its loads go to. Beyond the caches (200k grains and up) each of those is a miss
          // that the loop otherwise waits for (BENCHMARKS.md, stop 8).
          const std::uint32_t ja = pair_j[std::min(p + kPrefetchPairsAhead, p_last)];
          __builtin_prefetch(sx + ja);
          __builtin_prefetch(sr + ja);
          __builtin_prefetch(bv + ja);
          __builtin_prefetch(bw + ja);
          __builtin_prefetch(bm + ja);
          __builtin_prefetch(inv_inertia + ja);
          __builtin_prefetch(ja < b_end ? force + ja : spill_f + (ja - b_end), 1);
          __builtin_prefetch(ja < b_end ? torque + ja : spill_t + (ja - b_end), 1);
        }
        if (i_frozen && !active[j]) continue;  // neither moves: history kept, no load
        const Vec3 d = sx[j] - xi;
        const double dist2 = d.squaredNorm();
        const double rs = ri + sr[j];
        fill_slot(nk, p, j, j, d.x(), d.y(), d.z(), dist2, history[p].tangential);
        // A pair out of touch has no history; a touching one gets its new history at the flush.
        history[p].tangential = Vec3::Zero();
        // Only touching pairs stay in the batch (the slot is reused otherwise): a branch-free
        // compaction, since a branch on contact would be mispredicted about a third of the time.
        nk += dist2 < rs * rs ? 1 : 0;
        if (nk == kContactBatch) flush();
      }
    }
    Vec3 fi = Vec3::Zero(), ti = Vec3::Zero();
    if (!i_frozen) {
      for (std::uint32_t p = wall_start[i]; p < wall_start[i + 1]; ++p) {
        const Wall& wall = wall_list[wall_index[p]];
        Vec3 n_out;
        const double gap = wall.distance(xi, n_out);
        if (!(gap > 0.0)) {
          // Centre on or past the wall: the normal and overlap come from the signed distance.
          Vec3 f, t;
          wall_entry_forces(p, i, scan, f, t);
          fi += f;
          ti += t;
          continue;
        }
        const std::size_t k = nw;
        // d points from the centre to the contact plane; dist2 = gap^2 exactly, so |d| = gap.
        walls.dx[k] = -n_out.x() * gap;
        walls.dy[k] = -n_out.y() * gap;
        walls.dz[k] = -n_out.z() * gap;
        walls.dist2[k] = gap * gap;
        walls.ri[k] = ri;
        walls.mi[k] = mbi;
        walls.inv_ii[k] = inv_ii;
        walls.vx[k] = vix;
        walls.vy[k] = viy;
        walls.vz[k] = viz;
        walls.wix[k] = wix;
        walls.wiy[k] = wiy;
        walls.wiz[k] = wiz;
        if constexpr (!Spheres) {
          walls.oix[k] = oi.x();
          walls.oiy[k] = oi.y();
          walls.oiz[k] = oi.z();
        }
        const Vec3 h = wall_history[p].tangential;
        walls.hx[k] = h.x();
        walls.hy[k] = h.y();
        walls.hz[k] = h.z();
        wall_history[p].tangential = Vec3::Zero();
        fill_pair_params(walls, k, params_i[wall.material]);
        walls.pair[k] = p;
        walls.body_i[k] = bi;
        walls.sphere_i[k] = i;
        nw += gap < ri ? 1 : 0;
        if (nw == kContactBatch) flush_walls();
      }
    }
    for (std::uint32_t p = nl.mesh_start[i]; p < nl.mesh_start[i + 1]; ++p) {
      Vec3 f, t;
      mesh_entry_forces(p, i, contacts, scan, f, t);
      fi += f;
      ti += t;
    }
    force[bi] += fi;
    torque[bi] += ti;
  }
  flush();
  flush_walls();
}

double DemWorld::finish_chunk(std::size_t chunk, bool kick, bool drift_next) {
  auto& st = state_;
  const Vec3 g = model_.settings.gravity;
  const double drag = drag_rate_;
  const double half = 0.5 * model_.settings.time_step;
  const std::uint32_t b_begin = scratch_.chunk_body[chunk], b_end = scratch_.chunk_body[chunk + 1];
  // With frozen grains only the loaded bodies (the others' loads are zero and stay so).
  const bool listed = scratch_.frozen > 0;
  for (std::size_t u = 0; u < chunk; ++u) {
    // Earlier chunks' loads on this chunk's bodies, in chunk order.
    const std::uint32_t first = scratch_.chunk_body[u + 1];
    const std::uint32_t last = first + static_cast<std::uint32_t>(scratch_.spill_force[u].size());
    if (listed) {  // the loaded ones only: no other entry was written (force_chunk)
      for (std::uint32_t k = scratch_.chunk_loaded[chunk]; k < scratch_.chunk_loaded[chunk + 1]; ++k) {
        const std::uint32_t b = scratch_.loaded_bodies[k];
        if (b >= last) break;
        st.body_force[b] += scratch_.spill_force[u][b - first];
        st.body_torque[b] += scratch_.spill_torque[u][b - first];
      }
      continue;
    }
    for (std::uint32_t b = std::max(first, b_begin); b < std::min(last, b_end); ++b) {
      st.body_force[b] += scratch_.spill_force[u][b - first];
      st.body_torque[b] += scratch_.spill_torque[u][b - first];
    }
  }
  const std::uint32_t k_begin = listed ? scratch_.chunk_loaded[chunk] : b_begin;
  const std::uint32_t k_end = listed ? scratch_.chunk_loaded[chunk + 1] : b_end;
  if (drift_next && !scratch_.all_spheres) return finish_and_drift_clumps(b_begin, b_end, *scratch_.clump_blocks[chunk]);
  if (!listed && !(drag > 0)) {
    // The same operations as below, on the coordinates, so that the loop vectorises (the
    // divisions of the kick dominated it one grain at a time). Clumps' spins follow in blocks.
    double* const f = st.body_force.data()->data();
    double* const v = st.body_v.data()->data();
    double* const w = st.body_w.data()->data();
    const double* const t = st.body_torque.data()->data();
    const double* const inertia = st.body_inertia.data()->data();
    const double* const m = st.body_mass.data();
    const double gx = g.x(), gy = g.y(), gz = g.z();
    if (drift_next) {
      // The finish of this step (below) and the next step's first kick and drift (step()),
      // written as there, in one walk: the arrays are read and written once instead of twice.
      const double dt = model_.settings.time_step;
      double* const x = st.body_x.data()->data();
      double* const sx = st.sphere_x.data()->data();
      const double* const r = st.neighbours.position_at_build.data()->data();
      double moved2 = 0;
#pragma omp simd reduction(max : moved2)
      for (std::uint32_t b = b_begin; b < b_end; ++b) {
        const std::size_t c = 3 * static_cast<std::size_t>(b);
        const double mb = m[b];
        const double fx = f[c] + mb * gx, fy = f[c + 1] + mb * gy, fz = f[c + 2] + mb * gz;
        f[c] = fx, f[c + 1] = fy, f[c + 2] = fz;
        const double hm = half / mb;
        const double ux = v[c] + hm * fx, uy = v[c + 1] + hm * fy, uz = v[c + 2] + hm * fz;
        const double hi = half / inertia[c];
        const double sx0 = w[c] + hi * t[c], sy0 = w[c + 1] + hi * t[c + 1], sz0 = w[c + 2] + hi * t[c + 2];
        const double vx = ux + hm * fx, vy = uy + hm * fy, vz = uz + hm * fz;
        v[c] = vx, v[c + 1] = vy, v[c + 2] = vz;
        const double px = x[c] + dt * vx, py = x[c + 1] + dt * vy, pz = x[c + 2] + dt * vz;
        x[c] = px, x[c + 1] = py, x[c + 2] = pz;
        sx[c] = px, sx[c + 1] = py, sx[c + 2] = pz;
        w[c] = sx0 + hi * t[c], w[c + 1] = sy0 + hi * t[c + 1], w[c + 2] = sz0 + hi * t[c + 2];
        const double dx = px - r[c], dy = py - r[c + 1], dz = pz - r[c + 2];
        moved2 = std::max(moved2, dx * dx + dy * dy + dz * dz);
      }
      return moved2;
    }
    const bool spin = kick && scratch_.all_spheres;
    const bool linear = kick;
#pragma omp simd
    for (std::uint32_t b = b_begin; b < b_end; ++b) {
      const std::size_t c = 3 * static_cast<std::size_t>(b);
      const double mb = m[b];
      const double fx = f[c] + mb * gx, fy = f[c + 1] + mb * gy, fz = f[c + 2] + mb * gz;
      f[c] = fx, f[c + 1] = fy, f[c + 2] = fz;
      if (linear) {
        const double hm = half / mb;
        v[c] += hm * fx, v[c + 1] += hm * fy, v[c + 2] += hm * fz;
      }
      if (spin) {
        const double hi = half / inertia[c];
        w[c] += hi * t[c], w[c + 1] += hi * t[c + 1], w[c + 2] += hi * t[c + 2];
      }
    }
  } else {
    for (std::uint32_t k = k_begin; k < k_end; ++k) {
      const std::uint32_t b = listed ? scratch_.loaded_bodies[k] : k;
      if (listed && !scratch_.body_active[b]) {
        st.body_force[b].setZero();
        st.body_torque[b].setZero();
        continue;
      }
      st.body_force[b] += st.body_mass[b] * g;
      if (drag > 0) {
        st.body_force[b] -= (drag * st.body_mass[b]) * st.body_v[b];
        const Vec3 wb = st.body_q[b].conjugate() * st.body_w[b];
        st.body_torque[b] -= drag * (st.body_q[b] * Vec3(st.body_inertia[b].cwiseProduct(wb)));
      }
      if (kick) {
        if (scratch_.all_spheres) {
          second_kick(b);
        } else {
          st.body_v[b] += (half / st.body_mass[b]) * st.body_force[b];  // the spins in blocks below
        }
      }
    }
  }
  if (!kick || scratch_.all_spheres) return 0;
  // Clumps' angular velocities in vectorised blocks of the chunk's active bodies (a frozen
  // grain has no spin and no torque: nothing to kick).
  ClumpBlock& block = *scratch_.clump_blocks[chunk];
  std::uint32_t ids[kClumpBlock];
  std::uint32_t k = k_begin;
  while (k < k_end) {
    std::size_t n = 0;
    for (; k < k_end && n < kClumpBlock; ++k) {
      const std::uint32_t b = listed ? scratch_.loaded_bodies[k] : k;
      if (!listed || scratch_.body_active[b]) ids[n++] = b;
    }
    if (n == 0) break;
    load_clump_block(ids, n, block);
    kick_clumps(block, half);
    for (std::size_t k = 0; k < n; ++k) st.body_w[ids[k]] = Vec3(block.wx[k], block.wy[k], block.wz[k]);
  }
  return 0;
}

double DemWorld::finish_and_drift_clumps(std::uint32_t b_begin, std::uint32_t b_end, ClumpBlock& block) {
  // The finish (gravity, the second half kicks) and the next step's first kick and drift, with
  // the operations of finish_chunk, kick_clumps and drift_clumps in their order (the same bits
  // as step by step): the linear part in one walk over the chunk, then the spins in blocks
  // loaded once for both half kicks and the rotation (kick_and_rotate_clumps), the spheres
  // placed as each block is done. Bisphere bed: finish and drift 0.45 s against 0.66 s per 500
  // steps on 1 thread, 0.28 s against 0.38 on 2 (BENCHMARKS.md, stop 22).
  auto& st = state_;
  const Vec3 g = model_.settings.gravity;
  const double dt = model_.settings.time_step;
  const double half = 0.5 * dt;
  const double gx = g.x(), gy = g.y(), gz = g.z();
  double* const f = st.body_force.data()->data();
  double* const v = st.body_v.data()->data();
  double* const x = st.body_x.data()->data();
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

ForceScan DemWorld::merged_chunk_scans() const {
  ForceScan all;
  for (const ForceScan& s : scratch_.chunk_scan) {
    // Chunks cover ascending sphere ranges: the first deepest overlap and the first crowded
    // sphere are those of the lowest chunk, as in a serial scan.
    if (s.worst > all.worst) {
      all.worst = s.worst;
      all.worst_sphere = s.worst_sphere;
    }
    if (all.crowded < 0) all.crowded = s.crowded;
  }
  return all;
}

bool DemWorld::scan_stops(const ForceScan& scan) const {
  return scan.crowded >= 0 || scan.worst > model_.settings.max_overlap_ratio;
}

void DemWorld::check_scan(const ForceScan& scan) const {
  const auto& st = state_;
  if (scan.crowded >= 0) {
    const auto s = static_cast<std::size_t>(scan.crowded);
    throw SimulationError(fmt::format("step {} (t = {:.6g} s): sphere id {} touches more than {} separate regions "
                                      "of one mesh body (a mesh with many overlapping parts or a crushed grain)",
                                      st.step, st.time, st.sphere_id[s], kMeshSlots));
  }
  if (scan.worst > model_.settings.max_overlap_ratio) {
    const auto s = static_cast<std::size_t>(scan.worst_sphere);
    const Vec3 x = st.sphere_x[s];
    throw SimulationError(fmt::format(
        "step {} (t = {:.6g} s): overlap of {:.3g} R* at sphere id {} (body id {}) at ({:.6g}, {:.6g}, {:.6g}) m "
        "exceeds the bound {:.3g} R*: the time step is too large for the impact speeds, or grains were "
        "inserted overlapping",
        st.step, st.time, scan.worst, st.sphere_id[s], st.body_id[st.sphere_body[s]], x.x(), x.y(), x.z(),
        model_.settings.max_overlap_ratio));
  }
}

bool DemWorld::can_drift_ahead() const {
  // The drift's and the finish's plain walks (step(), finish_chunk and finish_and_drift_clumps):
  // none frozen, no drag.
  return scratch_.frozen == 0 && !(drag_rate_ > 0) && model_.settings.kernel != ForceKernel::reference;
}

void DemWorld::compute_forces(bool kick, bool drift_next) {
  auto& st = state_;
  if (!model_.mesh_bodies.empty()) {
    scratch_.mesh_kin.resize(model_.mesh_bodies.size());
    for (std::size_t b = 0; b < scratch_.mesh_kin.size(); ++b) scratch_.mesh_kin[b] = mesh_body_kinematics(b, st.time);
  }
  const int team = team_size();
  if (model_.settings.kernel == ForceKernel::reference) {
    compute_forces_reference();
    if (kick) {
      const long nb = static_cast<long>(st.body_count());
#pragma omp parallel for num_threads(team) if (team > 1) schedule(static)
      for (long b = 0; b < nb; ++b) second_kick(static_cast<std::uint32_t>(b));
    }
    if (!model_.mesh_bodies.empty()) accumulate_body_loads();
    return;
  }
  const std::size_t chunks = scratch_.chunk_body.size() - 1;
  const bool spheres = scratch_.all_spheres;
  const bool rolling = model_.settings.rolling == RollingModel::constant_torque;
  const bool prefetch = prefetch_partners();
  if (!scratch_.body_pair_start.empty()) {
    // The body pairs' held bits are read again once a pass has gone through the sphere rows.
    if (scratch_.frozen > 0) scratch_.body_pairs_held = false;
    else if (!scratch_.body_pairs_held) refresh_body_pair_held();
  }
  using Clock = std::chrono::steady_clock;
  const auto forces_started = Clock::now();
  if (phase_seconds_.chunk_forces.size() < chunks) phase_seconds_.chunk_forces.resize(chunks, 0.0);
  auto run_chunk = [&](std::size_t c) {
    const auto chunk_started = Clock::now();
    scratch_.chunk_scan[c] = ForceScan{};
    auto& contacts = scratch_.chunk_contacts[c];
    auto& scan = scratch_.chunk_scan[c];
    constexpr RollingModel kTorque = RollingModel::constant_torque, kNone = RollingModel::none;
    if (prefetch) {
      if (spheres) {
        if (rolling) force_chunk<true, kTorque, true>(c, contacts, scan);
        else force_chunk<true, kNone, true>(c, contacts, scan);
      } else {
        if (rolling) force_chunk<false, kTorque, true>(c, contacts, scan);
        else force_chunk<false, kNone, true>(c, contacts, scan);
      }
    } else {
      if (spheres) {
        if (rolling) force_chunk<true, kTorque, false>(c, contacts, scan);
        else force_chunk<true, kNone, false>(c, contacts, scan);
      } else {
        if (rolling) force_chunk<false, kTorque, false>(c, contacts, scan);
        else force_chunk<false, kNone, false>(c, contacts, scan);
      }
    }
    phase_seconds_.chunk_forces[c] += seconds_since(chunk_started);
  };
  Clock::time_point finish_started;
  drift_next = drift_next && kick && can_drift_ahead();
  // A step that will stop on its scan (check_scan) does not drift ahead: the state it stops
  // with is the finished one, as without drift_next.
  auto scan_passes = [&]() { return !scan_stops(merged_chunk_scans()); };
  double moved2 = 0;
  bool drifted = false;
  if (team == 1) {
    for (std::size_t c = 0; c < chunks; ++c) run_chunk(c);
    finish_started = Clock::now();
    drifted = drift_next && scan_passes();
    for (std::size_t c = 0; c < chunks; ++c) moved2 = std::max(moved2, finish_chunk(c, kick, drifted));
  } else {
#pragma omp parallel num_threads(team) reduction(max : moved2)
    {
      // Chunks are fixed by the settings; which thread runs one does not change its sums. Each
      // thread takes a contiguous run of chunks (the bodies it drifted, about).
      const auto nt = static_cast<std::size_t>(omp_get_num_threads());
      const auto t = static_cast<std::size_t>(omp_get_thread_num());
      const std::size_t c_first = chunks * t / nt, c_last = chunks * (t + 1) / nt;
      for (std::size_t c = c_first; c < c_last; ++c) run_chunk(c);
#pragma omp barrier
#pragma omp master
      finish_started = Clock::now();
      const bool drift = drift_next && scan_passes();  // the same answer on every thread
#pragma omp master
      drifted = drift;
      for (std::size_t c = c_first; c < c_last; ++c) moved2 = std::max(moved2, finish_chunk(c, kick, drift));
    }
  }
  if (drifted) {
    drifted_ahead_ = true;
    moved2_ahead_ = moved2;
    ++drifts_ahead_;
  }
  phase_seconds_.forces += std::chrono::duration<double>(finish_started - forces_started).count();
  phase_seconds_.finish += seconds_since(finish_started);
  const ForceScan all = merged_chunk_scans();
  check_scan(all);
  scratch_.max_overlap_seen = all.worst;
  scratch_.max_overlap_sphere = all.worst_sphere < 0 ? 0 : static_cast<std::uint32_t>(all.worst_sphere);
  if (!model_.mesh_bodies.empty()) accumulate_body_loads();
}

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
        const ContactResult r = rolling == RollingModel::constant_torque
                                    ? hertz_mindlin<RollingModel::constant_torque>(pp, k, nl.pair_history[p])
                                    : hertz_mindlin<RollingModel::none>(pp, k, nl.pair_history[p]);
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

void DemWorld::check_state() const {
  const auto& st = state_;
  const auto& s = model_.settings;
  for (std::size_t b = 0; b < st.body_count(); ++b) {
    const Vec3& x = st.body_x[b];
    const Vec3& v = st.body_v[b];
    if (!x.allFinite() || !v.allFinite() || !st.body_w[b].allFinite()) {
      throw SimulationError(fmt::format("step {} (t = {:.6g} s): particle id {} has a non-finite position or "
                                        "velocity (last position ({:.6g}, {:.6g}, {:.6g}) m)",
                                        st.step, st.time, st.body_id[b], x.x(), x.y(), x.z()));
    }
    if ((x.array() < s.domain_lo.array()).any() || (x.array() > s.domain_hi.array()).any()) {
      throw SimulationError(fmt::format(
          "step {} (t = {:.6g} s): particle id {} left the domain at ({:.6g}, {:.6g}, {:.6g}) m with velocity "
          "({:.4g}, {:.4g}, {:.4g}) m/s (domain [{:.4g}, {:.4g}, {:.4g}] - [{:.4g}, {:.4g}, {:.4g}])",
          st.step, st.time, st.body_id[b], x.x(), x.y(), x.z(), v.x(), v.y(), v.z(), s.domain_lo.x(),
          s.domain_lo.y(), s.domain_lo.z(), s.domain_hi.x(), s.domain_hi.y(), s.domain_hi.z()));
    }
  }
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
    const double* const w = st.body_w.data()->data() + 3 * b0;
    const double* const t = st.body_torque.data()->data() + 3 * b0;
    const double* const in = st.body_inertia.data()->data() + 3 * b0;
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
  // gathered or laid out per sphere were slower (BENCHMARKS.md, stop 22).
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

void DemWorld::step(bool next_step_follows) {
  const int team = team_size();
  auto& st = state_;
  const long nb = static_cast<long>(st.body_count());
  if (!st.neighbours.valid) {
    update_spheres();
    rebuild_neighbours();
    compute_forces(false);
  }
  // First half kick and drift, the spheres moved with their bodies, and the largest squared
  // displacement since the last rebuild: one pass, one thread team.
  const Vec3* const ref = st.neighbours.position_at_build.data();
  const bool any_frozen = scratch_.frozen > 0;
  const auto drift_started = std::chrono::steady_clock::now();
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
    double* const x = st.body_x.data()->data();
    double* const v = st.body_v.data()->data();
    double* const w = st.body_w.data()->data();
    double* const sx = st.sphere_x.data()->data();
    const double* const f = st.body_force.data()->data();
    const double* const t = st.body_torque.data()->data();
    const double* const inertia = st.body_inertia.data()->data();
    const double* const m = st.body_mass.data();
    const double* const r = ref->data();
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
  phase_seconds_.drift += seconds_since(drift_started);
  st.time += model_.settings.time_step;
  ++st.step;
  // Every grain stays within skin/2 of its build position (pairs: relative motion < skin), and
  // each mesh within skin/2 of its pose at the mesh entries' build, so no centre moves a skin
  // in any body frame: a mesh that moved too far needs only its own entries made again.
  const double trigger = 0.5 * model_.settings.skin;
  if (moved2 > trigger * trigger) {
    rebuild_neighbours();
  } else if (!model_.mesh_bodies.empty() && mesh_travel_bound() > trigger) {
    rebuild_mesh_entries();
  }
  // With the second half kick, and the next step's drift unless this step's state is checked.
  const bool check = model_.settings.check_interval > 0 && st.step % model_.settings.check_interval == 0;
  compute_forces(true, next_step_follows && !check);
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
  for (std::size_t b = 0; b < st.body_count(); ++b) {
    const double v2 = st.body_v[b].squaredNorm();
    v2sum += v2;
    s.max_speed = std::max(s.max_speed, std::sqrt(v2));
    s.translational_ke += 0.5 * st.body_mass[b] * v2;
    const Vec3 wb = st.body_q[b].conjugate() * st.body_w[b];
    s.kinetic_energy += 0.5 * wb.dot(st.body_inertia[b].cwiseProduct(wb));
  }
  s.kinetic_energy += s.translational_ke;
  s.rms_speed = st.body_count() ? std::sqrt(v2sum / static_cast<double>(st.body_count())) : 0;
  const auto& nl = st.neighbours;
  if (nl.valid) {
    s.neighbour_pairs = static_cast<std::int64_t>(nl.pair_j.size());
    for (std::size_t i = 0; i + 1 < nl.pair_start.size(); ++i) {
      for (std::uint32_t p = nl.pair_start[i]; p < nl.pair_start[i + 1]; ++p) {
        const std::uint32_t j = nl.pair_j[p];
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
  for (std::uint32_t c : scratch_.mesh_load_count) s.mesh_contacts += c;
  s.frozen_grains = static_cast<std::int64_t>(scratch_.frozen);
  return s;
}

}  // namespace helica
