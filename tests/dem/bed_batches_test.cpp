// Bed building in batches: when the insertion lattice of a container cannot take all the grains
// at once (a closed cylinder, a low box), they are poured in batches and the bed still reaches
// its fill height at rest.
#include <gtest/gtest.h>

#include "dem/bed.hpp"
#include "dem/setup.hpp"
#include "io/config.hpp"

namespace helica {
namespace {

TEST(BedBatches, LowContainerIsFilledInSeveralPours) {
  // 2 mm spheres in a 12 x 12 mm box only 13 mm tall: the lattice (spacing 2.2 mm) has at
  // most 5 x 5 x 5 sites, the fill to 8 mm needs 0.62 V / v = 170 grains. (At 12 mm the last
  // batch's single lattice layer fitted or not depending on round-off in the settled top.)
  const DemSetup s = read_dem_setup(ConfigDocument::from_string(R"(
[medium]
material = "glass_beads"
shape = "sphere"
diameter = 0.002
[container]
type = "box"
max = [0.012, 0.012, 0.013]
material = "abs"
[bed]
fill_height = 0.008
settle_time_max = 0.6
settle_drag_rate = 30.0
[simulation]
threads = 2
)",
                                                                "low_box.toml"));
  const int lattice_sites = 5 * 5 * 5;
  DemWorld world(s.model);
  const BedReport rep = build_bed(world, s);
  EXPECT_GT(rep.grains, static_cast<std::size_t>(lattice_sites));
  EXPECT_TRUE(rep.settled);
  EXPECT_NEAR(rep.surface_mean, 0.008, 0.002);  // within a grain diameter of the fill height
  EXPECT_GT(rep.solid_fraction, 0.5);
}

TEST(BedWithoutGravity, TheFreeFallIsBoundedBySettleTimeMaxOrOneSecond) {
  // Without gravity the free fall from the lattice, sqrt(2 h / g), has no end: with drag
  // settling (whose free fall runs before any rest check) it lasted 245 s of simulated time
  // (45 min of wall) whatever settle_time_max said. Now it lasts at most max(settle_time_max,
  // 1 s), and each later phase at most settle_time_max. 8 mm grains keep that second cheap.
  const DemSetup s = read_dem_setup(ConfigDocument::from_string(R"(
[environment]
gravity = 0.0
[medium]
material = "glass_beads"
shape = "sphere"
diameter = 0.008
[container]
type = "box"
max = [0.04, 0.04, 0.12]
material = "abs"
[bed]
fill_height = 0.03
settle_time_max = 0.05
settle_drag_rate = 20.0
[simulation]
threads = 1
)",
                                                                "no_gravity.toml"));
  DemWorld world(s.model);
  const BedReport rep = build_bed(world, s);
  // Free fall (1 s) and rest checks (0.05 s) before the trim, then one more phase of 0.05 s.
  EXPECT_LE(rep.settle_time, 1.0 + 0.05 + 0.05 + 0.01);
  EXPECT_GE(rep.settle_time, 1.0);
  EXPECT_GT(rep.grains, 0u);
}

}  // namespace
}  // namespace helica
