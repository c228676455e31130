// The fast force kernel (loads accumulated straight into the bodies, threads owning contiguous
// body ranges with spill buffers at the seams) against the reference per-pair-buffer kernel on
// random dense configurations: spheres, clumps, walls, a spinning mesh and frozen grains.
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <random>
#include <span>

#include "dem/checkpoint.hpp"
#include "dem/setup.hpp"
#include "dem_test_util.hpp"

namespace helica {
namespace {

constexpr double kR = 1e-3;  // m

// clumps: bispheres and tetraspheres; bispheres: bispheres alone; mixed: spheres and bispheres
// (the last two go through the body pairs, world.hpp).
enum class Grains { spheres, clumps, bispheres, mixed };

// A 6 x 6 x 5 jittered lattice of grains pressed together (overlaps up to ~0.1 R*) in a
// walled box, with random velocities and spins, so that nearly every pair is in contact.
DemWorld random_pack(Grains grains, ForceKernel kernel, int threads, std::uint64_t seed, double skin = -1,
                     double cohesion = 0) {
  DemModel m = test::simple_model(2e7, 0.3, 2500, 0.6, 0.4, 0.05, 2e-6);
  if (skin > 0) m.settings.skin = skin;
  if (cohesion > 0) {  // SJKR on every pair, walls included
    m.settings.cohesion = CohesionModel::sjkr;
    for (PairParams& p : m.pair_table) p.cohesion_energy_density = cohesion;
  }
  m.settings.kernel = kernel;
  m.settings.threads = threads;
  m.settings.min_grains_per_thread = 0;  // real threads even on these few grains
  m.settings.max_overlap_ratio = 1.0;
  m.shapes.push_back(sphere_shape(2 * kR));
  m.shapes.push_back(bisphere_shape(2 * kR, 1.3));
  m.shapes.push_back(tetrasphere_shape(2.4 * kR));
  const double spacing = grains == Grains::spheres ? 1.96 * kR : grains == Grains::clumps ? 2.2 * kR : 2.22 * kR;
  ContainerSpec box;
  box.min = Vec3(-0.49 * spacing, -0.49 * spacing, -0.49 * spacing);
  box.max = Vec3(5.49 * spacing, 5.49 * spacing, 5.0 * spacing);
  box.open_top = true;
  add_container_walls(box, m);
  DemWorld w(std::move(m));
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int k = 0; k < 5; ++k) {
    for (int j = 0; j < 6; ++j) {
      for (int i = 0; i < 6; ++i) {
        const Vec3 x = spacing * Vec3(i, j, k) + 0.02 * kR * Vec3(u(rng), u(rng), u(rng));
        const Vec3 v = 0.05 * Vec3(u(rng), u(rng), u(rng));
        const Vec3 om = 50.0 * Vec3(u(rng), u(rng), u(rng));
        const double scale = 1.0 + 0.05 * u(rng);
        if (grains == Grains::spheres) {
          w.add_body(0, scale, 0, x, Quat::Identity(), v, om);
        } else {
          const Quat q = Quat(u(rng), u(rng), u(rng), u(rng)).normalized();
          const auto alternate = static_cast<std::uint32_t>((i + j + k) % 2);
          const std::uint32_t shape = grains == Grains::clumps ? 1 + alternate : grains == Grains::mixed ? alternate : 1;
          w.add_body(shape, scale, 0, x, q, v, om);
        }
      }
    }
  }
  return w;
}

double max_abs(std::span<const Vec3> a) {
  double m = 0;
  for (const auto& x : a) m = std::max(m, x.cwiseAbs().maxCoeff());
  return m;
}

double max_diff(std::span<const Vec3> a, std::span<const Vec3> b) {
  double m = 0;
  for (std::size_t i = 0; i < a.size(); ++i) m = std::max(m, (a[i] - b[i]).cwiseAbs().maxCoeff());
  return m;
}

// Forces, torques and tangential histories after each step agree to round-off (relative to
// the largest load), with identical neighbour lists; positions stay within 1e-12 m. `first`:
// the reference's statistics after the first step (how dense the check was).
void expect_same_physics(DemWorld& ref, DemWorld& fast, int steps, DemStats& first) {
  for (int s = 0; s < steps; ++s) {
    ref.step();
    fast.step();
    const DemState& a = ref.state();
    const DemState& b = fast.state();
    ASSERT_EQ(a.neighbours.pair_j, b.neighbours.pair_j) << "step " << s;
    ASSERT_EQ(a.body_id, b.body_id);
    const double f_scale = max_abs(a.body_force), t_scale = max_abs(a.body_torque);
    ASSERT_GT(f_scale, 0.0) << "step " << s;
    ASSERT_GT(t_scale, 0.0) << "step " << s;
    EXPECT_LE(max_diff(a.body_force, b.body_force), 1e-9 * f_scale) << "step " << s;
    EXPECT_LE(max_diff(a.body_torque, b.body_torque), 1e-9 * t_scale) << "step " << s;
    double h_scale = 0, h_diff = 0;
    for (std::size_t p = 0; p < a.neighbours.pair_history.size(); ++p) {
      const Vec3& ha = a.neighbours.pair_history[p].tangential;
      h_scale = std::max(h_scale, ha.cwiseAbs().maxCoeff());
      h_diff = std::max(h_diff, (ha - b.neighbours.pair_history[p].tangential).cwiseAbs().maxCoeff());
    }
    EXPECT_LE(h_diff, 1e-9 * h_scale) << "step " << s;
    EXPECT_LE(max_diff(a.body_x, b.body_x), 1e-12) << "step " << s;
    if (s == 0) first = ref.stats();
  }
}

TEST(ForceKernel, FastMatchesReferenceForSpheres) {
  for (int threads : {1, 2, 3}) {
    DemWorld ref = random_pack(Grains::spheres, ForceKernel::reference, 1, 17);
    DemWorld fast = random_pack(Grains::spheres, ForceKernel::fast, threads, 17);
    DemStats first;
    expect_same_physics(ref, fast, 60, first);
    EXPECT_GT(first.contacts, 300) << "the pack must be dense for the check to mean anything";
    EXPECT_GT(first.wall_contacts, 20);
  }
}

// The cohesion model through the batched law and through the reference kernel's scalar law:
// the same loads, spheres and clumps (1e6 J/m^3: a pull as large as Hertz at these overlaps).
TEST(ForceKernel, FastMatchesReferenceWithCohesion) {
  for (Grains grains : {Grains::spheres, Grains::clumps}) {
    for (int threads : {1, 2}) {
      DemWorld ref = random_pack(grains, ForceKernel::reference, 1, 23, -1, 1e6);
      DemWorld fast = random_pack(grains, ForceKernel::fast, threads, 23, -1, 1e6);
      DemStats first;
      expect_same_physics(ref, fast, 40, first);
      EXPECT_GT(first.contacts, 100);
    }
  }
}

TEST(ForceKernel, FastMatchesReferenceForClumps) {
  for (int threads : {1, 2}) {
    DemWorld ref = random_pack(Grains::clumps, ForceKernel::reference, 1, 5);
    DemWorld fast = random_pack(Grains::clumps, ForceKernel::fast, threads, 5);
    DemStats first;
    expect_same_physics(ref, fast, 60, first);
    EXPECT_GT(first.contacts, 100);
  }
}

// Beds of one- and two-sphere grains take the grain pairs by body pair (four sphere pairs
// tested at once, histories cleared where a pair parts): the same physics as the reference,
// step by step, through contacts that end and begin, on one and two threads.
TEST(ForceKernel, BodyPairsMatchReference) {
  for (Grains grains : {Grains::bispheres, Grains::mixed}) {
    for (int threads : {1, 2}) {
      DemWorld ref = random_pack(grains, ForceKernel::reference, 1, 23);
      DemWorld fast = random_pack(grains, ForceKernel::fast, threads, 23);
      DemStats first, later;
      expect_same_physics(ref, fast, 1, first);
      ASSERT_TRUE(fast.grain_pairs_by_body());
      EXPECT_GT(first.contacts, 100) << "the pack must be dense for the check to mean anything";
      // Pairs that part and pairs that meet: the reference's touching set changes.
      std::vector<std::uint8_t> touching(ref.state().neighbours.pair_history.size());
      auto mark = [&](std::vector<std::uint8_t>& t) {
        const auto& h = ref.state().neighbours.pair_history;
        t.resize(h.size());
        for (std::size_t p = 0; p < h.size(); ++p) t[p] = h[p].tangential.isZero(0.0) ? 0 : 1;
      };
      mark(touching);
      long parted = 0, met = 0;
      for (int s = 0; s < 150; ++s) {
        const std::int64_t builds = ref.state().neighbours.builds;
        expect_same_physics(ref, fast, 1, later);
        if (::testing::Test::HasFailure()) return;
        std::vector<std::uint8_t> now;
        mark(now);
        if (ref.state().neighbours.builds == builds) {
          for (std::size_t p = 0; p < now.size(); ++p) {
            parted += touching[p] && !now[p];
            met += !touching[p] && now[p];
          }
        }
        touching.swap(now);
      }
      EXPECT_GT(parted, 20) << "contacts must end during the check";
      EXPECT_GT(met, 20) << "contacts must begin during the check";
    }
  }
  // A bed with four-sphere grains keeps the sphere rows.
  DemWorld clumps = random_pack(Grains::clumps, ForceKernel::fast, 1, 5);
  clumps.step();
  EXPECT_FALSE(clumps.grain_pairs_by_body());
}

// Grains on a spinning triangulated plate, the outer ones frozen by the active region: two
// layers of 2 kR spheres, or of spinning bispheres (1.8 kR wide, aspect 1.1) lying along x,
// pressed 0.01 kR onto the plate, the layer below and the next grain along x (one of four
// sphere pairs), 0.02 kR apart along y.
DemWorld grains_on_plate(ForceKernel kernel, int threads, const std::function<void(DemModel&)>& adjust = {},
                         Grains grains = Grains::spheres, int across = 10) {
  DemModel m = test::simple_model(1e7, 0.3, 2500, 0.5, 0.5, 0.05, 1e-5);
  m.settings.kernel = kernel;
  m.settings.threads = threads;
  m.settings.min_grains_per_thread = 0;
  m.settings.active_distance = 0.003;
  const bool clumps = grains == Grains::clumps;
  m.shapes.push_back(clumps ? bisphere_shape(1.8 * kR, 1.1) : sphere_shape(2 * kR));
  TriangleMesh plate;
  const int n = 8;
  const double h = 0.005;
  for (int j = 0; j <= n; ++j) {
    for (int i = 0; i <= n; ++i) plate.vertices.emplace_back(-h + 2 * h * i / n, -h + 2 * h * j / n, 0.0);
  }
  auto v = [&](int i, int j) { return static_cast<std::uint32_t>(j * (n + 1) + i); };
  for (int j = 0; j < n; ++j) {
    for (int i = 0; i < n; ++i) {
      plate.triangles.push_back({v(i, j), v(i + 1, j), v(i + 1, j + 1)});
      plate.triangles.push_back({v(i, j), v(i + 1, j + 1), v(i, j + 1)});
    }
  }
  PrescribedMotion motion;
  motion.axis_world = Vec3::UnitZ();
  motion.rpm = 60;
  m.mesh_bodies.push_back(make_mesh_body("plate", plate, 1, Pose{}, motion));
  m.walls.push_back(test::floor_plane(-1e-4));
  if (adjust) adjust(m);
  DemWorld w(std::move(m));
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int k = 0; k < 2; ++k) {
    for (int j = 0; j < across; ++j) {
      for (int i = 0; i < across; ++i) {
        const double ci = i - 0.5 * (across - 1), cj = j - 0.5 * (across - 1);
        const Vec3 x = clumps ? Vec3(1.97 * kR * ci, 1.82 * kR * cj, 0.89 * kR + 1.78 * kR * k)
                              : Vec3(1.98 * kR * ci, 1.98 * kR * cj, 0.99 * kR + 1.96 * kR * k);
        const Vec3 jitter = 0.01 * kR * Vec3(u(rng), u(rng), 0.0);
        const Vec3 v = 0.02 * Vec3(u(rng), u(rng), u(rng));
        if (clumps) {
          w.add_body(0, 1.0, 0, x, Quat::Identity(), v, 50.0 * Vec3(u(rng), u(rng), u(rng)));
        } else {
          w.add_body(0, 1.0, 0, x + jitter, Quat::Identity(), v);
        }
      }
    }
  }
  return w;
}

// The plate's grains, the fast kernel on 1 and 2 threads against the reference: loads, frozen
// grains and the plate's force and axis torque.
void expect_plate_matches_reference(Grains grains) {
  for (int threads : {1, 2}) {
    DemWorld ref = grains_on_plate(ForceKernel::reference, 1, {}, grains);
    DemWorld fast = grains_on_plate(ForceKernel::fast, threads, {}, grains);
    DemStats first;
    expect_same_physics(ref, fast, 100, first);
    EXPECT_GT(first.frozen_grains, 10);
    EXPECT_LT(first.frozen_grains, 180);
    EXPECT_EQ(ref.stats().frozen_grains, fast.stats().frozen_grains);
    EXPECT_GT(first.mesh_contacts, 10);
    EXPECT_GT(first.contacts, 50);
    if (grains == Grains::clumps) {
      EXPECT_GT(first.neighbour_pairs, 2 * first.contacts) << "most clump candidates must be apart for the check";
    }
    const Vec3 fa = ref.body_loads()[0].loads.force_world(), fb = fast.body_loads()[0].loads.force_world();
    EXPECT_LE((fa - fb).norm(), 1e-9 * fa.norm());
    EXPECT_NEAR(ref.body_loads()[0].axis_torque, fast.body_loads()[0].axis_torque,
                1e-9 * std::abs(ref.body_loads()[0].axis_torque));
  }
}

TEST(ForceKernel, FastMatchesReferenceWithMeshAndFrozenGrains) { expect_plate_matches_reference(Grains::spheres); }

// The clumps' force pass has its own candidate loop (touching pairs picked first, then
// batched), frozen pairs included: the plate with bispheres, whose candidates are mostly apart.
TEST(ForceKernel, FastMatchesReferenceForClumpsWithMeshAndFrozenGrains) {
  expect_plate_matches_reference(Grains::clumps);
}

TEST(ForceKernel, FastKernelIsDeterministicForEachThreadCount) {
  for (int threads : {1, 2}) {
    DemWorld a = random_pack(Grains::clumps, ForceKernel::fast, threads, 9);
    DemWorld b = random_pack(Grains::clumps, ForceKernel::fast, threads, 9);
    a.run(100);
    b.run(100);
    EXPECT_EQ(serialize_state(a.state()), serialize_state(b.state()));
  }
}

TEST(ForceKernel, PartnerPrefetchChangesNoBit) {
  // Prefetching is a hint to the memory system: on and off give the same state, spheres and
  // clumps, one and two threads.
  for (Grains grains : {Grains::spheres, Grains::clumps}) {
    for (int threads : {1, 2}) {
      DemWorld on = random_pack(grains, ForceKernel::fast, threads, 13);
      DemWorld off = random_pack(grains, ForceKernel::fast, threads, 13);
      DemModel on_model = on.model(), off_model = off.model();
      on_model.settings.prefetch = PartnerPrefetch::on;
      off_model.settings.prefetch = PartnerPrefetch::off;
      DemWorld a(on_model), b(off_model);
      a.set_state(on.state());
      b.set_state(off.state());
      a.run(100);
      b.run(100);
      EXPECT_GE(a.state().neighbours.builds, 1);
      EXPECT_EQ(serialize_state(a.state()), serialize_state(b.state()));
    }
  }
}

// Two runs of the same grains whose memory order may differ: positions agree to 1e-12 m and
// spins to 1e-9 of the largest, grain by persistent id.
void expect_same_grains_by_id(const DemState& a, const DemState& b) {
  ASSERT_EQ(a.next_body_id, b.next_body_id);
  std::vector<std::size_t> slot_a(a.next_body_id), slot_b(b.next_body_id);
  for (std::size_t k = 0; k < a.body_count(); ++k) slot_a[a.body_id[k]] = k;
  for (std::size_t k = 0; k < b.body_count(); ++k) slot_b[b.body_id[k]] = k;
  double dx = 0, dw = 0, w_max = 0;
  for (std::uint32_t id = 0; id < a.next_body_id; ++id) {
    dx = std::max(dx, (a.body_x[slot_a[id]] - b.body_x[slot_b[id]]).cwiseAbs().maxCoeff());
    dw = std::max(dw, (a.body_w[slot_a[id]] - b.body_w[slot_b[id]]).cwiseAbs().maxCoeff());
    w_max = std::max(w_max, a.body_w[slot_a[id]].cwiseAbs().maxCoeff());
  }
  EXPECT_LT(dx, 1e-12);
  EXPECT_LT(dw, 1e-9 * w_max);
}

// The tangential history of live contacts crosses every neighbour rebuild, including the
// reordering of grains that comes with it (a pair whose grains swap places in memory gets its
// history flipped): a skin so thin that the list is rebuilt before nearly every step gives the
// same run as the usual skin, to round-off (only touching pairs carry loads in either).
TEST(ContactHistory, CarriedThroughReorderingRebuilds) {
  for (Grains grains : {Grains::spheres, Grains::clumps}) {
    DemWorld natural = random_pack(grains, ForceKernel::fast, 1, 5);
    DemWorld thin = random_pack(grains, ForceKernel::fast, 1, 5, 1e-9);
    int reordered = 0;
    for (int s = 0; s < 80; ++s) {
      const std::vector<std::uint32_t> before = thin.state().body_id;
      natural.step();
      thin.step();
      reordered += thin.state().body_id != before ? 1 : 0;
    }
    EXPECT_GE(reordered, 2);  // the grains really changed places in memory
    EXPECT_GT(thin.state().neighbours.builds, 60);
    EXPECT_LT(natural.state().neighbours.builds, 20);
    const DemState& a = natural.state();
    const DemState& b = thin.state();
    expect_same_grains_by_id(a, b);
  }
}

// Mesh entries rebuilt alone when only the mesh moved (the grains keep their pair list) give
// the run of a skin so thin that everything is rebuilt, from a fresh query, before nearly
// every step: the cached triangle lists miss no contact.
TEST(MeshEntries, RebuiltAloneWhenOnlyTheMeshMoved) {
  // Grains a thousand times denser than glass, without gravity, under a plate spinning at
  // 600 rpm: the plate, not the grains' own motion, sets the rebuilds (grains slide over new
  // facets within a few dozen steps), and the slow grain dynamics keep round-off from growing.
  auto heavy = [](double skin) {
    return [skin](DemModel& m) {
      for (Material& mat : m.materials) mat.density *= 1000;
      m.settings.gravity = Vec3::Zero();
      m.mesh_bodies[0].motion.rpm = 600;
      if (skin > 0) m.settings.skin = skin;
    };
  };
  DemWorld usual = grains_on_plate(ForceKernel::fast, 1, heavy(-1));
  DemWorld thin = grains_on_plate(ForceKernel::fast, 1, heavy(1e-9));
  std::int64_t most_contacts = 0;
  for (int s = 0; s < 400; ++s) {
    usual.step();
    thin.step();
    most_contacts = std::max(most_contacts, usual.stats().mesh_contacts);
  }
  EXPECT_GE(usual.mesh_only_rebuilds(), 2);
  EXPECT_LT(usual.state().neighbours.builds, usual.mesh_only_rebuilds() + 2);
  EXPECT_GT(thin.state().neighbours.builds, 300);
  EXPECT_GT(most_contacts, 10);
  const DemState& a = usual.state();
  const DemState& b = thin.state();
  expect_same_grains_by_id(a, b);
  const double ta = usual.body_loads()[0].axis_torque, tb = thin.body_loads()[0].axis_torque;
  EXPECT_GT(std::abs(ta), 0.0);
  EXPECT_NEAR(ta, tb, 1e-9 * std::abs(ta));
}

// The drift goes through the active clumps only (gathered into full blocks): every grain that
// moves (non-zero velocity or spin) must be advanced, and a frozen one must stay exactly where
// it was frozen, its orientation unrenormalised, over steps with rebuilds in between.
TEST(ForceKernel, DriftAdvancesEveryActiveClumpAndLeavesFrozenOnesExactly) {
  for (int threads : {1, 2}) {
    DemWorld w = grains_on_plate(ForceKernel::fast, threads, {}, Grains::clumps);
    w.run(1);
    const std::int64_t builds0 = w.state().neighbours.builds;
    long frozen_seen = 0, moving_seen = 0;
    for (int step = 0; step < 300; ++step) {
      const DemState before = w.state();
      w.run(1);
      const DemState& after = w.state();
      ASSERT_EQ(before.body_count(), after.body_count());
      if (after.neighbours.builds != before.neighbours.builds) continue;  // a rebuild reorders
      for (std::size_t b = 0; b < after.body_count(); ++b) {
        const bool still = before.body_v[b].isZero(0.0) && before.body_w[b].isZero(0.0) &&
                           before.body_force[b].isZero(0.0) && before.body_torque[b].isZero(0.0);
        if (still) {
          ++frozen_seen;
          ASSERT_EQ(after.body_x[b], before.body_x[b]) << "frozen body " << b << " moved, step " << step;
          ASSERT_EQ(after.body_q[b].coeffs(), before.body_q[b].coeffs()) << "frozen body " << b << " turned";
        } else {
          ++moving_seen;
          // One drift of a moving grain changes its position or orientation.
          ASSERT_TRUE(after.body_x[b] != before.body_x[b] || after.body_q[b].coeffs() != before.body_q[b].coeffs())
              << "active body " << b << " was not advanced, step " << step << ", threads " << threads;
        }
      }
    }
    EXPECT_GT(w.state().neighbours.builds, builds0) << "the check must span a rebuild";
    EXPECT_GT(frozen_seen, 300 * 10);
    EXPECT_GT(moving_seen, 300 * 10);
  }
}


// Rebuilds take the pair rows of grains frozen since the last build (with only such grains
// around) from the old list. A restart knows nothing of how long grains have rested, so its
// first rebuilds search every row: the restarted run must continue bit for bit, neighbour
// list included, which fails if a carried row differs from the searched one.
TEST(ForceKernel, CarriedPairRowsEqualSearchedOnes) {
  for (Grains grains : {Grains::spheres, Grains::clumps}) {
    for (int threads : {1, 2}) {
      // 24 x 24 grains in each layer: the plate's reach covers the middle 10 x 10 or so.
      DemWorld straight = grains_on_plate(ForceKernel::fast, threads, {}, grains, 24);
      straight.run(200);
      DemWorld restarted = grains_on_plate(ForceKernel::fast, threads, {}, grains, 24);
      restarted.set_state(straight.state());
      const std::int64_t carried0 = straight.carried_pair_rows(), builds0 = straight.state().neighbours.builds;
      // Up to the first rebuild after the restart: the straight run carries rows there, the
      // restarted one searches them all.
      int steps = 0;
      while (restarted.state().neighbours.builds == builds0 && steps < 2000) {
        straight.run(1);
        restarted.run(1);
        ++steps;
      }
      ASSERT_EQ(straight.state().neighbours.builds, builds0 + 1);
      EXPECT_GT(straight.carried_pair_rows(), carried0) << "no row was carried: the check means nothing";
      EXPECT_EQ(restarted.carried_pair_rows(), 0);
      // (compared as a whole; the two byte strings are too long to print)
      EXPECT_TRUE(serialize_state(straight.state()) == serialize_state(restarted.state())) << "at the first rebuild";
      straight.run(400);
      restarted.run(400);
      EXPECT_GT(straight.state().neighbours.builds, builds0 + 2);
      EXPECT_TRUE(serialize_state(straight.state()) == serialize_state(restarted.state()))
          << (grains == Grains::clumps ? "clumps" : "spheres") << ", threads " << threads;
    }
  }
}

}  // namespace
}  // namespace helica
