// The neighbour list a rebuild makes against an all-pairs search: exactly the pairs of spheres
// of different grains whose gap at the build positions is under the skin, each row ascending.
#include <gtest/gtest.h>

#include <algorithm>
#include <random>
#include <utility>
#include <vector>

#include "dem/setup.hpp"
#include "dem_test_util.hpp"

namespace helica {
namespace {

constexpr double kR = 1e-3;  // m

// A jittered 12 x 12 x 12 lattice moving at random velocities (so that lists are rebuilt) of
// polydisperse spheres (one-sphere grains are stored in cell order: the search walks runs of
// consecutive indices) or of bispheres in random orientations (their spheres are not in cell
// order: the cell-by-cell search). Gaps of ~0.1-0.5 R against a 0.3 R skin: some pairs in, some out.
DemWorld lattice(bool bispheres, int threads, std::uint64_t seed) {
  DemModel m = test::simple_model(2e7, 0.3, 2500, 0.6, 0.4, 0.05, 1e-6, Vec3::Zero());
  m.settings.skin = 0.3 * kR;
  m.settings.threads = threads;
  m.settings.min_grains_per_thread = 0;  // real threads even on these few grains
  m.shapes.push_back(sphere_shape(2 * kR));
  m.shapes.push_back(bisphere_shape(2 * kR / 1.1, 1.1));
  DemWorld w(std::move(m));
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const double spacing = 2.2 * kR;
  for (int k = 0; k < 12; ++k) {
    for (int j = 0; j < 12; ++j) {
      for (int i = 0; i < 12; ++i) {
        const Vec3 x = spacing * Vec3(i, j, k) + 0.05 * kR * Vec3(u(rng), u(rng), u(rng));
        const double scale = 0.95 + 0.05 * u(rng);
        const Quat q = bispheres ? Quat(u(rng), u(rng), u(rng), u(rng)).normalized() : Quat::Identity();
        const Vec3 v = 0.5 * Vec3(u(rng), u(rng), u(rng));
        w.add_body(bispheres ? 1 : 0, scale, 0, x, q, v);
      }
    }
  }
  return w;
}

// Pairs (i, j), i < j, of spheres of different grains with gap < skin at the build positions.
std::vector<std::pair<std::uint32_t, std::uint32_t>> all_pairs(const DemState& st, double skin) {
  const auto& x = st.neighbours.position_at_build;
  std::vector<std::pair<std::uint32_t, std::uint32_t>> pairs;
  for (std::uint32_t i = 0; i < st.sphere_count(); ++i) {
    for (std::uint32_t j = i + 1; j < st.sphere_count(); ++j) {
      if (st.sphere_body[i] == st.sphere_body[j]) continue;
      const double cut = st.sphere_radius[i] + st.sphere_radius[j] + skin;
      if ((x[j] - x[i]).squaredNorm() < cut * cut) pairs.emplace_back(i, j);
    }
  }
  return pairs;
}

std::vector<std::pair<std::uint32_t, std::uint32_t>> listed_pairs(const DemState& st) {
  const auto& nl = st.neighbours;
  std::vector<std::pair<std::uint32_t, std::uint32_t>> pairs;
  for (std::uint32_t i = 0; i + 1 < nl.pair_start.size(); ++i) {
    for (std::uint32_t p = nl.pair_start[i]; p < nl.pair_start[i + 1]; ++p) {
      if (p > nl.pair_start[i]) {
        EXPECT_LT(nl.pair_j[p - 1], nl.pair_j[p]) << "row " << i << " not ascending";
      }
      pairs.emplace_back(i, nl.pair_j[p]);
    }
  }
  return pairs;
}

TEST(NeighbourList, EqualsAllPairsSearch) {
  for (const bool bispheres : {false, true}) {
    for (const int threads : {1, 2}) {
      DemWorld w = lattice(bispheres, threads, 7);
      w.run(400);  // the first step builds the list, later ones from a list and a reordered state
      const DemState& st = w.state();
      ASSERT_TRUE(st.neighbours.valid);
      EXPECT_GE(st.neighbours.builds, 3);
      const auto expected = all_pairs(st, w.model().settings.skin);
      const auto listed = listed_pairs(st);
      EXPECT_GT(expected.size(), st.body_count()) << "a test with few pairs checks little";
      EXPECT_EQ(listed, expected) << (bispheres ? "bispheres" : "spheres") << ", " << threads << " threads";
    }
  }
}

}  // namespace
}  // namespace helica
