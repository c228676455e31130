// The bricks: cuts along the longest side, work in proportion to ranks, every point owned by
// the brick that holds it, and the ranks near a point found as a search of every brick finds them.
#include "domain/brick_tree.hpp"

#include <gtest/gtest.h>

#include <random>

#include "core/error.hpp"

namespace helica {
namespace {

const auto kOneProcess = [](std::vector<std::int64_t>&) {};

std::vector<Vec3> uniform_points(std::size_t n, const Vec3& lo, const Vec3& hi, unsigned seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0, 1);
  std::vector<Vec3> p(n);
  for (auto& x : p) x = lo + (hi - lo).cwiseProduct(Vec3(u(rng), u(rng), u(rng)));
  return p;
}

TEST(BrickTree, ALongBedIsCutAlongItsLengthIntoEqualShares) {
  const Vec3 lo(0, 0, 0), hi(2.0, 0.4, 0.1);  // the S4 bed's proportions
  const auto points = uniform_points(40000, lo, hi, 1);
  const std::vector<std::int64_t> work(points.size(), 1);
  const BrickTree tree = BrickTree::cut(4, points, work, lo, hi, kOneProcess);
  ASSERT_EQ(tree.ranks(), 4);
  for (const auto& [axis, place] : tree.cuts()) EXPECT_EQ(axis, 0);  // 2 m against 0.4 m: x, then x again
  std::vector<int> count(4, 0);
  for (const Vec3& x : points) ++count[static_cast<std::size_t>(tree.owner(x))];
  for (int c : count) EXPECT_NEAR(c, 10000, 100);  // 1 %: the cut lies on a bin edge of width/65536
}

TEST(BrickTree, CutsFollowTheWorkNotTheVolume) {
  // Three quarters of the work in the first tenth of the bed (a vehicle there): the halves
  // hold equal work, so the first cut lies inside that tenth.
  const Vec3 lo(0, 0, 0), hi(1.0, 0.2, 0.2);
  const auto points = uniform_points(20000, lo, hi, 2);
  std::vector<std::int64_t> work(points.size());
  std::int64_t total = 0, below = 0;
  for (std::size_t i = 0; i < points.size(); ++i) total += work[i] = points[i].x() < 0.1 ? 27 : 1;
  const BrickTree tree = BrickTree::cut(2, points, work, lo, hi, kOneProcess);
  ASSERT_EQ(tree.cuts().size(), 1u);
  EXPECT_EQ(tree.cuts()[0].first, 0);
  EXPECT_LT(tree.cuts()[0].second, 0.1);
  for (std::size_t i = 0; i < points.size(); ++i) below += tree.owner(points[i]) == 0 ? work[i] : 0;
  EXPECT_NEAR(static_cast<double>(below) / total, 0.5, 0.01);
}

TEST(BrickTree, EveryPointLiesInItsOwnersBrickAndNearRanksAreThoseWithinReach) {
  const Vec3 lo(-0.1, 0, 0), hi(0.2, 0.15, 0.1);
  const auto points = uniform_points(5000, lo, hi, 3);
  const std::vector<std::int64_t> work(points.size(), 1);
  for (int ranks : {1, 3, 5, 8}) {
    const BrickTree tree = BrickTree::cut(ranks, points, work, lo, hi, kOneProcess);
    std::vector<int> near;
    // Points inside and outside the grains' extent (every place has an owner).
    for (const Vec3& x : uniform_points(400, lo - Vec3::Constant(0.05), hi + Vec3::Constant(0.05), 4)) {
      const int owner = tree.owner(x);
      EXPECT_EQ(tree.brick(owner).distance(x), 0.0);
      const double reach = 0.02;
      tree.ranks_within(x, reach, owner, near);
      std::vector<int> expected;
      for (int r = 0; r < ranks; ++r) {
        if (r != owner && tree.brick(r).distance(x) < reach) expected.push_back(r);
      }
      EXPECT_EQ(near, expected) << ranks << " ranks";
    }
  }
}

TEST(BrickTree, ATreeOfMoreBricksThanGrainsStillCoversSpace) {
  const std::vector<Vec3> points{Vec3(0, 0, 0), Vec3(1e-3, 0, 0)};
  const std::vector<std::int64_t> work{1, 1};
  const BrickTree tree = BrickTree::cut(4, points, work, points[0], points[1], kOneProcess);
  EXPECT_EQ(tree.ranks(), 4);
  EXPECT_NE(tree.owner(points[0]), tree.owner(points[1]));
  EXPECT_THROW(BrickTree::cut(0, points, work, points[0], points[1], kOneProcess), Error);
}

}  // namespace
}  // namespace helica
