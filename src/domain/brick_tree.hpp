// The bricks a DEM system is cut into, one per rank: recursive bisection along the longest axis
// of the grains' extent, each cut placed so that the two sides hold work in proportion to ranks.
#pragma once

#include <cstdint>
#include <functional>
#include <span>
#include <vector>

#include "core/types.hpp"

namespace helica {

// Box = [lo, hi); the outer faces of the outer bricks are at infinity, so every point has a brick.
struct Brick {
  Vec3 lo, hi;
  double distance(const Vec3& x) const;  // 0 inside
};

class BrickTree {
 public:
  BrickTree() = default;  // one brick, everything
  // Cuts for `ranks` bricks. `points` and `work` are this rank's share of the grains (centre,
  // integer work: contacts and such); `sum` adds a vector element-wise over the ranks (every
  // rank calls cut() together; with one process, the identity). `extent_lo/hi`: the box the
  // grains lie in (the same on every rank), whose longest side is cut first.
  static BrickTree cut(int ranks, std::span<const Vec3> points, std::span<const std::int64_t> work,
                       const Vec3& extent_lo, const Vec3& extent_hi,
                       const std::function<void(std::vector<std::int64_t>&)>& sum);

  int ranks() const { return static_cast<int>(bricks_.size()); }
  int owner(const Vec3& x) const;
  const Brick& brick(int rank) const { return bricks_.at(static_cast<std::size_t>(rank)); }
  // Ranks other than `except` whose brick comes closer to x than `reach`, ascending.
  void ranks_within(const Vec3& x, double reach, int except, std::vector<int>& out) const;
  // The cuts (axis, place) in tree order, to compare trees or to print them.
  std::vector<std::pair<int, double>> cuts() const;

 private:
  struct Node {
    int axis = -1;  // -1: a leaf, brick `rank`
    double cut = 0;
    int below = -1, above = -1;  // children: x[axis] < cut, x[axis] >= cut
    int rank = 0;
  };
  std::vector<Node> nodes_{Node{}};
  std::vector<Brick> bricks_{Brick{Vec3::Constant(-kInf), Vec3::Constant(kInf)}};
  static constexpr double kInf = 1e300;
};

}  // namespace helica
