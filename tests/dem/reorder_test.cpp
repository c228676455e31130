// The rebuild's spatial reorder moves every array of a body and of its spheres together: on a
// bed large enough for the gathered permutation (over 2 MB of orientations) and on a small one
// (cycle walks in place), each grain still has its own position, velocity, spin, size and ids.
#include <gtest/gtest.h>

#include <algorithm>
#include <numeric>
#include <random>
#include <vector>

#include "dem/setup.hpp"
#include "dem_test_util.hpp"

namespace helica {
namespace {

constexpr double kR = 1e-3;  // m

struct Grain {
  Vec3 x, v, w;
  double scale;
};

// Grains on a spaced lattice (no contacts, no gravity), inserted in a shuffled order so that
// the first rebuild's reorder is a large permutation; each grain's values follow from its
// lattice site, so they identify it.
void check_reorder(int nx, int ny, int nz, int threads) {
  DemModel m = test::simple_model(2e7, 0.3, 2500, 0.6, 0.4, 0.05, 1e-6, Vec3::Zero());
  m.settings.threads = threads;
  m.settings.min_grains_per_thread = 0;
  m.shapes.push_back(sphere_shape(2 * kR));
  DemWorld w(std::move(m));
  std::vector<int> sites(static_cast<std::size_t>(nx * ny * nz));
  std::iota(sites.begin(), sites.end(), 0);
  std::mt19937_64 rng(11);
  std::shuffle(sites.begin(), sites.end(), rng);
  std::vector<Grain> grains;  // by body id (insertion order)
  for (const int site : sites) {
    const int i = site % nx, j = (site / nx) % ny, k = site / (nx * ny);
    Grain g;
    g.x = 3.0 * kR * Vec3(i, j, k);
    g.v = 1e-3 * Vec3(std::sin(site), std::cos(site), 0.5);
    g.w = Vec3(site % 7, site % 5, site % 3);
    g.scale = 0.8 + 0.2 * (site % 11) / 10.0;
    w.add_body(0, g.scale, 0, g.x, Quat::Identity(), g.v, g.w);
    grains.push_back(g);
  }
  const DemState before = w.state();
  w.step();
  const DemState& st = w.state();
  ASSERT_EQ(st.neighbours.builds, 1);
  ASSERT_EQ(st.body_count(), grains.size());
  const double dt = w.model().settings.time_step;
  std::size_t moved = 0;
  for (std::size_t b = 0; b < st.body_count(); ++b) {
    const std::uint32_t id = st.body_id[b];
    ASSERT_LT(id, grains.size());
    moved += id != b ? 1 : 0;
    const Grain& g = grains[id];
    EXPECT_LT((st.body_x[b] - (g.x + dt * g.v)).norm(), 1e-15) << "body id " << id;
    EXPECT_EQ(st.body_v[b], g.v) << "body id " << id;
    EXPECT_EQ(st.body_w[b], g.w) << "body id " << id;
    EXPECT_EQ(st.body_scale[b], g.scale) << "body id " << id;
    EXPECT_EQ(st.body_mass[b], before.body_mass[id]) << "body id " << id;
    EXPECT_EQ(st.body_inertia[b], before.body_inertia[id]) << "body id " << id;
    EXPECT_EQ(st.body_q[b].coeffs(), before.body_q[id].coeffs()) << "body id " << id;
    ASSERT_EQ(st.body_sphere_count[b], 1u);
    const std::uint32_t s = st.body_first_sphere[b];
    EXPECT_EQ(st.sphere_body[s], b);
    EXPECT_EQ(st.sphere_id[s], before.sphere_id[before.body_first_sphere[id]]) << "body id " << id;
    EXPECT_EQ(st.sphere_radius[s], before.sphere_radius[before.body_first_sphere[id]]) << "body id " << id;
    EXPECT_EQ(st.sphere_x[s], st.body_x[b]) << "body id " << id;
  }
  EXPECT_GT(moved, grains.size() / 2) << "the reorder should have moved most grains";
}

TEST(Reorder, LargeBedKeepsEachGrainsData) {
  // 70,000 grains: 2.2 MB of orientations, past the 2 MB at which the reorder gathers.
  check_reorder(50, 40, 35, 1);
  check_reorder(50, 40, 35, 2);
}

TEST(Reorder, SmallBedKeepsEachGrainsData) {
  check_reorder(12, 10, 8, 1);
  check_reorder(12, 10, 8, 2);
}

}  // namespace
}  // namespace helica
