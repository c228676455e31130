// A DistributedWorld on one rank (no launcher): the serial engine's result to round-off, the
// grain count kept, and its gathered state a serial world continues from.
#include "domain/distributed_world.hpp"

#include <gtest/gtest.h>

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

TEST(OneRank, TheActiveRegionAroundAMeshBodyIsRefusedNamingItsKey) {
  DemSetup setup = test::pour_setup(0.016);
  const DemState whole = test::poured_state(setup);
  setup.model.settings.active_distance = 0.01;
  const Ranks one;
  // Without mesh bodies (a bed settling) it freezes nothing, and the ranks take it.
  EXPECT_NO_THROW(DistributedWorld(one, setup.model, whole));
  const TriangleMesh rod = make_revolved_solid({{0, 0.001}, {0.003, 0.001}, {0.003, 0.03}, {0, 0.03}}, 12);
  Pose pose;
  pose.position = Vec3(0.008, 0.008, 0);
  setup.model.mesh_bodies.push_back(make_mesh_body("rod", rod, 1, pose, PrescribedMotion{}, {}, whole.time));
  try {
    DistributedWorld parted(one, setup.model, whole);
    FAIL() << "accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("active_distance"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace helica
