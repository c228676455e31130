// A DistributedWorld on one rank (no launcher): the serial engine's result to round-off, the
// grain count kept, and its gathered state a serial world continues from.
#include "domain/distributed_world.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <utility>
#include <vector>

#include "dem/checkpoint.hpp"
#include "geometry/primitives.hpp"
#include "domain_test_util.hpp"

namespace helica {
namespace {

TEST(OneRank, APourGivesTheSerialResultToRoundOff) {
  const DemSetup setup = test::pour_setup(0.016);
  const DemState whole = test::poured_state(setup);
  DemWorld serial(setup.model);
  serial.set_state(whole);
  const Ranks one;
  DistributedWorld parted(one, setup.model, whole);
  serial.run(600);
  parted.run(600);
  EXPECT_EQ(parted.grain_count(), static_cast<std::int64_t>(whole.body_count()));
  EXPECT_GT(parted.counters().migrations, 0);
  const test::StateDifference d = test::difference(serial.state(), parted.gathered_state());
  ASSERT_TRUE(d.same_grains);
  // Round-off: the summation order of the contacts differs (another body order in the lists).
  EXPECT_LT(d.position, 1e-9);
  EXPECT_LT(d.velocity, 1e-6);
  const DemStats a = serial.stats(), b = parted.stats();
  EXPECT_GT(a.contacts, 100);
  EXPECT_NEAR(b.contacts, a.contacts, 2);
  EXPECT_NEAR(b.kinetic_energy, a.kinetic_energy, 1e-6 * a.kinetic_energy);
}

TEST(OneRank, TheGatheredStateIsOneASerialWorldContinues) {
  const DemSetup setup = test::pour_setup(0.016);
  const DemState whole = test::poured_state(setup);
  const Ranks one;
  DistributedWorld parted(one, setup.model, whole);
  parted.run(300);
  DemWorld serial(setup.model);
  serial.set_state(parted.gathered_state());  // its neighbour list used as is: it must be complete
  parted.run(300);
  serial.run(300);
  const test::StateDifference d = test::difference(serial.state(), parted.gathered_state());
  ASSERT_TRUE(d.same_grains);
  EXPECT_LT(d.position, 1e-9);
}

TEST(OneRank, TheGatheredStateKeepsTheActiveRegionsFlagsForASerialContinuation) {
  // With an active region a rebuild marks the grains still moving (they stay active): the
  // gathered state carries those flags with its list, so one process continues with the same
  // frozen grains as the ranks would.
  DemSetup setup = test::pour_setup(0.016);
  const DemState whole = test::poured_state(setup);
  setup.model.settings.active_distance = 0.002;
  const TriangleMesh rod = make_revolved_solid({{0, 0.001}, {0.002, 0.001}, {0.002, 0.012}, {0, 0.012}}, 12);
  Pose pose;
  pose.position = Vec3(0.004, 0.008, -0.02);  // below the floor: it only decides which grains may freeze
  setup.model.mesh_bodies.push_back(make_mesh_body("rod", rod, 1, pose, PrescribedMotion{}, {}, whole.time));
  const Ranks one;
  DistributedWorld parted(one, setup.model, whole);
  parted.run(50);
  const DemState gathered = parted.gathered_state();
  ASSERT_TRUE(gathered.neighbours.valid);
  ASSERT_EQ(gathered.neighbours.moving_at_build.size(), gathered.body_count());
  // By id: the flags of the ranks' own list.
  const DemState& local = parted.local().state();
  std::vector<std::pair<std::uint32_t, std::uint8_t>> mine, got;
  for (std::size_t b = 0; b < local.body_count(); ++b) mine.emplace_back(local.body_id[b], local.neighbours.moving_at_build[b]);
  for (std::size_t b = 0; b < gathered.body_count(); ++b) {
    got.emplace_back(gathered.body_id[b], gathered.neighbours.moving_at_build[b]);
  }
  std::sort(mine.begin(), mine.end());
  EXPECT_EQ(mine, got);
  std::size_t moving = 0;
  for (const auto& [id, m] : got) moving += m;
  EXPECT_GT(moving, 0u);  // the pour still moves
}

}  // namespace
}  // namespace helica
