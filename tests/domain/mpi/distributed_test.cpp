// One DEM system over the ranks this test was started on (mpirun -np 1..4, CTest label mpi):
// the serial engine's result to round-off, grains conserved through migrations, per-body loads
// summed in a fixed order, the same bits twice, checkpoints that any rank count continues,
// and an error on one rank stopping every rank with the same diagnostic.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <algorithm>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "core/error.hpp"
#include "dem/checkpoint.hpp"
#include "domain/bed_settler.hpp"
#include "domain/distributed_world.hpp"
#include "geometry/primitives.hpp"
#include "../domain_test_util.hpp"

namespace helica {

const Ranks* g_ranks = nullptr;  // the test program's ranks (main below)

namespace {

const Ranks& ranks() { return *g_ranks; }

// A vertical rod of `radius` spinning about its axis at `centre` and ploughing at `velocity`,
// added to the model, and the grains where it stands removed (a 0.15 mm gap to their surface).
void add_rod(DemSetup& setup, DemState& whole, const Vec3& centre, double radius, double height, const Vec3& velocity) {
  const TriangleMesh mesh = make_revolved_solid({{0, 0.001}, {radius, 0.001}, {radius, height}, {0, height}}, 24);
  PrescribedMotion spin;
  spin.rpm = 120;
  spin.velocity = velocity;
  spin.axis_point = centre;
  Pose pose;
  pose.position = centre;
  setup.model.mesh_bodies.push_back(make_mesh_body("rod", mesh, 1, pose, spin, {}, whole.time));
  DemWorld carve(setup.model);
  carve.set_state(whole);
  std::vector<bool> keep(whole.body_count());
  for (std::size_t b = 0; b < keep.size(); ++b) {
    const Vec3 d = whole.body_x[b] - centre;
    keep[b] = std::hypot(d.x(), d.y()) > radius + 0.00115;
  }
  carve.remove_bodies(keep);
  whole = carve.state();
}

TEST(Ranks, GroupsOfTwoNumberTheirRanksAndSumWithinTheGroupOnly) {
  // Ranks 0-1 form group 0, ranks 2-3 group 1 (a study's --ranks-per-run 2).
  const int group = ranks().rank() / 2;
  const std::unique_ptr<Ranks> mates = ranks().split(group);
  const int expected_size = std::min(2, ranks().size() - 2 * group);
  EXPECT_EQ(mates->size(), expected_size);
  EXPECT_EQ(mates->rank(), ranks().rank() % 2);
  std::vector<std::int64_t> v{ranks().rank() + 1};
  mates->sum(v);
  std::int64_t expected = 0;
  for (int r = 2 * group; r < 2 * group + expected_size; ++r) expected += r + 1;
  EXPECT_EQ(v[0], expected);
  const std::vector<std::string> names = mates->all_gather(std::to_string(ranks().rank()));
  ASSERT_EQ(names.size(), static_cast<std::size_t>(expected_size));
  EXPECT_EQ(names.front(), std::to_string(2 * group));
  // The whole still works after the groups.
  std::vector<std::int64_t> all{1};
  ranks().sum(all);
  EXPECT_EQ(all[0], ranks().size());
}

TEST(Distributed, TwoGrainsCollidingAcrossABrickBoundaryGiveTheSerialResult) {
  // Two 2 mm glass spheres meet head on at 0.5 m/s, without gravity, each on its own rank.
  DemSetup setup = test::pour_setup(0.016, "sphere");
  setup.model.settings.gravity = Vec3::Zero();
  setup.model.walls.clear();
  DemWorld serial(setup.model);
  serial.add_body(0, 1.0, 0, Vec3(0.0065, 0.008, 0.02), Quat::Identity(), Vec3(0.5, 0, 0));
  serial.add_body(0, 1.0, 0, Vec3(0.0095, 0.0081, 0.0201), Quat::Identity(), Vec3(-0.5, 0, 0));
  const DemState whole = serial.state();
  DistributedWorld parted(ranks(), setup.model, whole);
  if (ranks().size() > 1) {
    EXPECT_NE(parted.bricks().owner(whole.body_x[0]), parted.bricks().owner(whole.body_x[1]));
  }
  const double radius = whole.sphere_radius[0];
  bool touched = false;
  for (int i = 0; i < 2000; ++i) {
    serial.step();
    parted.step();
    touched = touched || serial.stats().contacts > 0;
  }
  EXPECT_TRUE(touched);
  EXPECT_EQ(parted.grain_count(), 2);
  const DemState gathered = parted.gathered_state();
  if (ranks().root()) {
    const test::StateDifference d = test::difference(serial.state(), gathered);
    ASSERT_TRUE(d.same_grains);
    EXPECT_LT(d.position, 1e-12 * radius);
    EXPECT_LT(d.velocity, 1e-12);
    EXPECT_LT(gathered.body_v[0].x(), 0);  // they bounced
  }
}

TEST(Distributed, APourOfBispheresMatchesOneRankAndKeepsEveryGrain) {
  // ~1,500 bispheres pouring into a 8 cm box, 2000 steps: grains cross the bricks (migrations)
  // and collide across them.
  const DemSetup setup = test::pour_setup(0.08);
  const DemState whole = test::poured_state(setup);
  DemWorld serial(setup.model);
  serial.set_state(whole);
  DistributedWorld parted(ranks(), setup.model, whole);
  serial.run(2000);
  parted.run(2000);
  EXPECT_EQ(parted.grain_count(), static_cast<std::int64_t>(whole.body_count()));
  std::vector<std::int64_t> moved{parted.counters().grains_moved};
  ranks().sum(moved);
  if (ranks().size() > 1) {
    EXPECT_GT(moved[0], 0);
  }
  const DemStats a = serial.stats(), b = parted.stats();
  EXPECT_GT(a.contacts, 500);
  EXPECT_NEAR(static_cast<double>(b.contacts), static_cast<double>(a.contacts), 0.002 * a.contacts);
  EXPECT_NEAR(b.kinetic_energy, a.kinetic_energy, 1e-6 * a.kinetic_energy);
  const DemState gathered = parted.gathered_state();
  if (ranks().root()) {
    const test::StateDifference d = test::difference(serial.state(), gathered);
    ASSERT_TRUE(d.same_grains);
    std::printf("rank count %d: largest difference from one rank %.3g m, %.3g m/s; %ld migrations\n",
                ranks().size(), d.position, d.velocity, static_cast<long>(parted.counters().migrations));
    EXPECT_LT(d.position, 1e-9);  // 1e-6 of a grain: round-off, grown through the collisions
  }
}

TEST(DistributedLarge, AClumpBedOf20000GrainsMatchesOneRank) {
  // ~20,000 bispheres in a 50 x 16 cm pour, 2000 steps (CTest runs it on 4 ranks only).
  const DemSetup setup = test::pour_setup(1.0);
  const DemState whole = test::poured_state(setup);
  DemWorld serial(setup.model);
  serial.set_state(whole);
  DistributedWorld parted(ranks(), setup.model, whole);
  serial.run(2000);
  parted.run(2000);
  EXPECT_GT(whole.body_count(), 15000u);
  EXPECT_EQ(parted.grain_count(), static_cast<std::int64_t>(whole.body_count()));
  const DemStats a = serial.stats(), b = parted.stats();
  EXPECT_NEAR(static_cast<double>(b.contacts), static_cast<double>(a.contacts), 0.002 * a.contacts);
  EXPECT_NEAR(b.kinetic_energy, a.kinetic_energy, 1e-6 * a.kinetic_energy);
  const DemState gathered = parted.gathered_state();
  if (ranks().root()) {
    const test::StateDifference d = test::difference(serial.state(), gathered);
    ASSERT_TRUE(d.same_grains);
    std::printf("%zu grains on %d ranks: largest difference from one rank %.3g m, %.3g m/s; contacts %ld / %ld\n",
                whole.body_count(), ranks().size(), d.position, d.velocity, static_cast<long>(b.contacts),
                static_cast<long>(a.contacts));
    EXPECT_LT(d.position, 1e-9);
  }
}

TEST(Distributed, ABedSettledOverTheRanksIsOneBedOnEveryRankAndTheSameBitsTwice) {
  // A bisphere pour settled as the bed builder does it (free fall, drag, trim), each settling
  // phase over the ranks and gathered back onto every rank.
  const DemSetup setup = test::pour_setup(0.032);
  DemWorld serial(setup.model), first(setup.model), second(setup.model);
  const BedReport alone = build_bed(serial, setup);
  DistributedBedSettler a(ranks()), b(ranks());
  const BedReport ra = build_bed(first, setup, {}, &a);
  build_bed(second, setup, {}, &b);
  const std::string bits = serialize_state(first.state());
  EXPECT_EQ(bits, serialize_state(second.state()));
  for (const std::string& other : ranks().all_gather(bits)) EXPECT_TRUE(other == bits);
  // The one-process bed as a bed: the pour is chaotic, so round-off of another summation order
  // moves grains across the trim height (560 grains alone, 555-563 on 1-4 ranks), and the bed's
  // measures agree as those of two pours do: its surface over this small box's few columns within
  // a quarter grain (0.17 d measured), its solid fraction within 0.02 (0.013).
  const double d = setup.medium.mean_size;
  EXPECT_EQ(ra.settled, alone.settled);
  EXPECT_EQ(first.state().step, serial.state().step);
  EXPECT_NEAR(static_cast<double>(ra.grains), static_cast<double>(alone.grains), 0.02 * alone.grains);
  EXPECT_NEAR(ra.surface_mean, alone.surface_mean, 0.25 * d);
  EXPECT_NEAR(ra.solid_fraction, alone.solid_fraction, 0.02);
  if (ranks().root()) {
    std::printf("bed over %d ranks: %zu grains (alone %zu), surface %.6g m (alone %.6g), solid fraction %.4f (alone "
                "%.4f)\n",
                ranks().size(), ra.grains, alone.grains, ra.surface_mean, alone.surface_mean, ra.solid_fraction,
                alone.solid_fraction);
  }
}

TEST(Distributed, AStateOnRankZeroAloneIsSentInSharesThatGiveTheSameBits) {
  // A pour part way through (a list with contact histories, as in a checkpoint), held by every
  // rank or by rank 0 alone: the same shares, the same bits after 300 more steps.
  const DemSetup setup = test::pour_setup(0.048);
  DemWorld serial(setup.model);
  serial.set_state(test::poured_state(setup));
  serial.run(200);
  const DemState whole = serial.state();
  ASSERT_TRUE(whole.neighbours.valid);
  DistributedWorld everywhere(ranks(), setup.model, whole);
  DistributedWorld sent(ranks(), setup.model, ranks().root() ? whole : DemState{}, {}, WholeState::on_rank0);
  EXPECT_EQ(serialize_state(everywhere.local().state()), serialize_state(sent.local().state()));
  EXPECT_EQ(everywhere.grain_count(), static_cast<std::int64_t>(whole.body_count()));
  EXPECT_EQ(sent.grain_count(), static_cast<std::int64_t>(whole.body_count()));
  everywhere.run(300);
  sent.run(300);
  const DemState a = everywhere.gathered_state(), b = sent.gathered_state();
  if (ranks().root()) {
    EXPECT_EQ(serialize_state(a), serialize_state(b));
  }
}

TEST(Distributed, TheSameRankCountGivesTheSameBitsTwice) {
  const DemSetup setup = test::pour_setup(0.048);
  const DemState whole = test::poured_state(setup);
  DistributedWorld first(ranks(), setup.model, whole), second(ranks(), setup.model, whole);
  first.run(700);
  second.run(700);
  const DemState a = first.gathered_state(), b = second.gathered_state();
  if (ranks().root()) {
    EXPECT_EQ(serialize_state(a), serialize_state(b));
  }
}

TEST(Distributed, AGatheredStateContinuesOnOneRankAndOnTheseRanks) {
  const DemSetup setup = test::pour_setup(0.048);
  const DemState whole = test::poured_state(setup);
  DistributedWorld through(ranks(), setup.model, whole);
  through.run(500);
  const DemState half = through.gathered_state();  // the checkpoint
  // Rank 0 writes it; every rank reads it, as a restart does.
  const std::string path = std::string(HELICA_BINARY_DIR) + "/test_scratch/domain_restart_" +
                           std::to_string(ranks().size()) + ".ckpt";
  std::filesystem::create_directories(std::filesystem::path(path).parent_path());
  if (ranks().root()) save_checkpoint(path, half, setup.model.shapes, {"glass_beads", "abs"}, "{}", "");
  ranks().barrier();
  const DemState restored = load_checkpoint(path).state;
  DistributedWorld resumed(ranks(), setup.model, restored);
  through.run(500);
  resumed.run(500);
  const DemState a = through.gathered_state(), b = resumed.gathered_state();
  if (ranks().root()) {
    DemWorld serial(setup.model);
    serial.set_state(restored);  // one rank, its list used as is
    serial.run(500);
    const test::StateDifference to_serial = test::difference(a, serial.state());
    const test::StateDifference to_resumed = test::difference(a, b);
    ASSERT_TRUE(to_serial.same_grains && to_resumed.same_grains);
    EXPECT_LT(to_serial.position, 1e-9);
    EXPECT_LT(to_resumed.position, 1e-9);
  }
}

TEST(Distributed, AScrewLikeRodGivesTheSerialLoads) {
  // A 3 mm rod standing in the middle of the box, spinning at 120 rpm and moving through the
  // pouring grains at 0.5 m/s: its force and axial torque from every rank's contacts, summed in rank order.
  DemSetup setup = test::pour_setup(0.048, "sphere");
  DemState whole = test::poured_state(setup);
  const double rod = 0.003;
  add_rod(setup, whole, Vec3(0.024, 0.008, 0), rod, 0.03, Vec3(0.5, 0, 0));  // and ploughing along the box
  DemWorld serial(setup.model);
  serial.set_state(whole);
  DistributedWorld parted(ranks(), setup.model, whole);
  double worst_force = 0, worst_torque = 0, largest = 0;
  std::int64_t touching = 0;
  for (int i = 0; i < 1500; ++i) {
    serial.step();
    parted.step();
    const MeshBodyLoads& s = serial.body_loads()[0];
    const MeshBodyLoads& p = parted.body_loads()[0];
    worst_force = std::max(worst_force, (s.loads.force_world() - p.loads.force_world()).norm());
    worst_torque = std::max(worst_torque, std::abs(s.axis_torque - p.axis_torque));
    largest = std::max(largest, s.loads.force_world().norm());
    touching = std::max<std::int64_t>(touching, static_cast<std::int64_t>(s.loads.contact_count()));
    EXPECT_EQ(s.loads.contact_count(), p.loads.contact_count()) << "step " << i;
  }
  EXPECT_GT(touching, 5);
  EXPECT_GT(largest, 0);
  // The grains' round-off differences (another summation order) grow through the contacts;
  // a contact's stiffness turns 1e-12 m into ~1e-6 N: 1e-6 of the largest load.
  EXPECT_LT(worst_force, 1e-6 * largest);
  EXPECT_LT(worst_torque, 1e-6 * largest * rod);
  // Every rank holds the same sums, bit for bit.
  const auto& loads = parted.body_loads()[0].loads;
  const Vec3 f = loads.force_world();
  const std::string mine(reinterpret_cast<const char*>(f.data()), sizeof(double) * 3);
  for (const std::string& other : ranks().all_gather(mine)) EXPECT_EQ(other, mine);
}

TEST(Distributed, AnActiveRegionFreezesTheSameGrainsAsOneRankAndTheirGhostsAreNotSent) {
  // A short rod spinning and ploughing at one end of a settled bed, with an active region of
  // 4 mm: the grains at rest beyond it freeze (also those other ranks hold as ghosts, whose
  // updates are then not sent); the rod's loads and the frozen count are the serial ones.
  DemSetup setup = test::pour_setup(0.048, "sphere");
  setup.bed.settle_time_max = 0.4;
  DemState whole = test::poured_state(setup);
  setup.model.settings.active_distance = 0.004;
  add_rod(setup, whole, Vec3(0.010, 0.008, 0), 0.003, 0.012, Vec3(0.2, 0, 0));
  whole.neighbours.valid = false;  // as a run starts on a bed
  DemWorld serial(setup.model);
  serial.set_state(whole);
  DistributedWorld parted(ranks(), setup.model, whole);
  double worst_force = 0, largest = 0;
  std::int64_t frozen = 0;
  for (int i = 0; i < 1500; ++i) {
    serial.step();
    parted.step();
    const MeshBodyLoads& s = serial.body_loads()[0];
    const MeshBodyLoads& p = parted.body_loads()[0];
    worst_force = std::max(worst_force, (s.loads.force_world() - p.loads.force_world()).norm());
    largest = std::max(largest, s.loads.force_world().norm());
    EXPECT_EQ(s.loads.contact_count(), p.loads.contact_count()) << "step " << i;
    if (i % 100 == 99) {
      const std::int64_t alone = serial.stats().frozen_grains;
      EXPECT_EQ(parted.stats().frozen_grains, alone) << "step " << i;
      frozen = std::max(frozen, alone);
    }
  }
  EXPECT_GT(frozen, static_cast<std::int64_t>(whole.body_count() / 4));
  EXPECT_GT(largest, 0);
  EXPECT_LT(worst_force, 1e-6 * largest);
  std::vector<std::int64_t> unsent{parted.counters().frozen_unsent};
  ranks().sum(unsent);
  if (ranks().size() > 1) {
    EXPECT_GT(unsent[0], 0);
  }
  if (ranks().root()) {
    std::printf("active region over %d ranks: %lld of %zu grains frozen, %lld ghost updates not sent, force within "
                "%.3g of its peak\n",
                ranks().size(), static_cast<long long>(frozen), whole.body_count(), static_cast<long long>(unsent[0]),
                worst_force / largest);
  }
}

TEST(Distributed, AGrainLeavingTheDomainStopsEveryRankWithOneDiagnostic) {
  DemSetup setup = test::pour_setup(0.048);
  setup.model.settings.check_interval = 1;
  DemState whole = test::poured_state(setup);
  // The last grain in id order is lifted just below the domain's top and thrown upwards: out
  // of the domain within a few steps, on whichever rank owns it.
  const Vec3 lift(0, 0, setup.model.settings.domain_hi.z() - 1e-4 - whole.body_x.back().z());
  whole.body_x.back() += lift;
  for (std::uint32_t k = 0; k < whole.body_sphere_count.back(); ++k) whole.sphere_x[whole.body_first_sphere.back() + k] += lift;
  whole.body_v.back() = Vec3(0, 0, 5.0);
  whole.neighbours.valid = false;
  DistributedWorld parted(ranks(), setup.model, whole);
  std::string message;
  try {
    parted.run(400);
  } catch (const SimulationError& e) {
    message = e.what();
  }
  EXPECT_NE(message.find("left the domain"), std::string::npos) << message;
  EXPECT_NE(message.find("particle id " + std::to_string(whole.body_id.back())), std::string::npos) << message;
  for (const std::string& other : ranks().all_gather(message)) EXPECT_EQ(other, message);
}

}  // namespace
}  // namespace helica

int main(int argc, char** argv) {
  helica::Ranks ranks(&argc, &argv);
  helica::g_ranks = &ranks;
  ::testing::InitGoogleTest(&argc, argv);
  if (!ranks.root()) {
    // One report: the other ranks run the same tests (the collectives need them) quietly.
    auto& listeners = ::testing::UnitTest::GetInstance()->listeners();
    delete listeners.Release(listeners.default_result_printer());
  }
  const int failed = RUN_ALL_TESTS();
  return ranks.any(failed != 0) ? 1 : 0;
}
