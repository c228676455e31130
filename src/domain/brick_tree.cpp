#include "domain/brick_tree.hpp"

#include <algorithm>
#include <cmath>

#include "core/error.hpp"

namespace helica {

double Brick::distance(const Vec3& x) const {
  const Vec3 below = (lo - x).cwiseMax(0.0);
  const Vec3 above = (x - hi).cwiseMax(0.0);
  return below.cwiseMax(above).norm();
}

namespace {

// One brick still to be cut: its node, its ranks and the part of the grains' extent it holds.
struct Pending {
  int node;
  int first_rank, ranks;
  Vec3 lo, hi;
  int axis = 0;
  double from = 0, width = 0;  // the histogram's range along the axis
};

constexpr int kBins = 256;

}  // namespace

BrickTree BrickTree::cut(int ranks, std::span<const Vec3> points, std::span<const std::int64_t> work,
                         const Vec3& extent_lo, const Vec3& extent_hi,
                         const std::function<void(std::vector<std::int64_t>&)>& sum) {
  if (ranks < 1) throw Error("brick tree: at least one brick");
  if (points.size() != work.size()) throw Error("brick tree: one work value per point");
  if (!extent_lo.allFinite() || !extent_hi.allFinite() || (extent_hi.array() < extent_lo.array()).any()) {
    throw Error("brick tree: the grains' extent is not a box");
  }
  BrickTree tree;
  tree.nodes_.assign(1, Node{});
  std::vector<Pending> level;
  if (ranks > 1) level.push_back({0, 0, ranks, extent_lo, extent_hi});
  tree.nodes_[0].rank = 0;
  // The node each point is in, followed down as the cuts are made.
  std::vector<int> node_of(points.size(), 0);
  std::vector<int> slot_of_node;
  while (!level.empty()) {
    slot_of_node.assign(tree.nodes_.size(), -1);
    for (std::size_t k = 0; k < level.size(); ++k) {
      Pending& p = level[k];
      slot_of_node[static_cast<std::size_t>(p.node)] = static_cast<int>(k);
      const Vec3 side = p.hi - p.lo;
      side.maxCoeff(&p.axis);
      p.from = p.lo[p.axis];
      p.width = side[p.axis];
    }
    // Two passes: the bin that holds the cut, then that bin in as many finer bins.
    std::vector<std::int64_t> hist;
    std::vector<double> cut_at(level.size());
    std::vector<std::int64_t> target(level.size()), below_bins(level.size(), 0);
    std::vector<char> done(level.size(), 0);  // no work or no width: cut in the middle
    for (int pass = 0; pass < 2; ++pass) {
      hist.assign(level.size() * (kBins + 1), 0);  // kBins bins and the node's total
      for (std::size_t i = 0; i < points.size(); ++i) {
        const int slot = slot_of_node[static_cast<std::size_t>(node_of[i])];
        if (slot < 0) continue;
        const Pending& p = level[static_cast<std::size_t>(slot)];
        std::int64_t* h = &hist[static_cast<std::size_t>(slot) * (kBins + 1)];
        h[kBins] += work[i];
        if (!(p.width > 0)) continue;
        const double u = (points[i][p.axis] - p.from) / p.width * kBins;
        if (pass == 1 && u < 0) continue;  // in earlier bins: counted in below_bins
        const long bin = std::clamp(static_cast<long>(std::floor(u)), 0L, static_cast<long>(kBins) - 1);
        if (pass == 1 && (u >= kBins || std::floor(u) > bin)) continue;  // in later bins
        h[bin] += work[i];
      }
      sum(hist);
      for (std::size_t k = 0; k < level.size(); ++k) {
        Pending& p = level[k];
        const std::int64_t* h = &hist[k * (kBins + 1)];
        if (pass == 0) {
          // Work below the cut in proportion to the ranks below it.
          const int below_ranks = p.ranks / 2;
          target[k] = static_cast<std::int64_t>(std::llround(static_cast<double>(h[kBins]) * below_ranks / p.ranks));
        }
        if (done[k]) continue;
        if (!(p.width > 0) || h[kBins] == 0) {
          cut_at[k] = p.from + 0.5 * p.width;
          p.width = 0;
          done[k] = 1;
          continue;
        }
        std::int64_t cum = pass == 0 ? 0 : below_bins[k];
        int bin = 0;
        while (bin < kBins - 1 && cum + h[bin] < target[k]) cum += h[bin++];
        // The cut at the bin's upper edge, or lower where that is nearer the target.
        const double bw = p.width / kBins;
        const bool lower = target[k] - cum < cum + h[bin] - target[k];
        cut_at[k] = p.from + bw * (bin + (lower ? 0 : 1));
        below_bins[k] = cum;
        p.from += bw * bin;
        p.width = bw;
      }
    }
    // The cuts become nodes; their halves are cut at the next level.
    std::vector<Pending> next;
    for (std::size_t k = 0; k < level.size(); ++k) {
      const Pending& p = level[k];
      Node& n = tree.nodes_[static_cast<std::size_t>(p.node)];
      n.axis = p.axis;
      n.cut = cut_at[k];
      const int below_ranks = p.ranks / 2;
      n.below = static_cast<int>(tree.nodes_.size());
      n.above = n.below + 1;
      Node below, above;
      below.rank = p.first_rank;
      above.rank = p.first_rank + below_ranks;
      tree.nodes_.push_back(below);
      tree.nodes_.push_back(above);
      Pending lo_half{n.below, p.first_rank, below_ranks, p.lo, p.hi};
      Pending hi_half{n.above, p.first_rank + below_ranks, p.ranks - below_ranks, p.lo, p.hi};
      const double c = std::clamp(cut_at[k], p.lo[p.axis], p.hi[p.axis]);
      lo_half.hi[p.axis] = c;
      hi_half.lo[p.axis] = c;
      if (lo_half.ranks > 1) next.push_back(lo_half);
      if (hi_half.ranks > 1) next.push_back(hi_half);
    }
    for (std::size_t i = 0; i < points.size(); ++i) {
      const Node& n = tree.nodes_[static_cast<std::size_t>(node_of[i])];
      if (n.axis >= 0) node_of[i] = points[i][n.axis] < n.cut ? n.below : n.above;
    }
    level = std::move(next);
  }
  // Each leaf's brick from the cuts on its path.
  tree.bricks_.assign(static_cast<std::size_t>(ranks), Brick{Vec3::Constant(-kInf), Vec3::Constant(kInf)});
  std::vector<std::pair<int, Brick>> stack{{0, Brick{Vec3::Constant(-kInf), Vec3::Constant(kInf)}}};
  while (!stack.empty()) {
    auto [i, box] = stack.back();
    stack.pop_back();
    const Node& n = tree.nodes_[static_cast<std::size_t>(i)];
    if (n.axis < 0) {
      tree.bricks_[static_cast<std::size_t>(n.rank)] = box;
      continue;
    }
    Brick below = box, above = box;
    below.hi[n.axis] = n.cut;
    above.lo[n.axis] = n.cut;
    stack.push_back({n.below, below});
    stack.push_back({n.above, above});
  }
  return tree;
}

int BrickTree::owner(const Vec3& x) const {
  int i = 0;
  while (nodes_[static_cast<std::size_t>(i)].axis >= 0) {
    const Node& n = nodes_[static_cast<std::size_t>(i)];
    i = x[n.axis] < n.cut ? n.below : n.above;
  }
  return nodes_[static_cast<std::size_t>(i)].rank;
}

void BrickTree::ranks_within(const Vec3& x, double reach, int except, std::vector<int>& out) const {
  out.clear();
  // Down the tree, into every side the sphere of radius `reach` around x reaches.
  int stack[128];
  int top = 0;
  stack[top++] = 0;
  while (top > 0) {
    const Node& n = nodes_[static_cast<std::size_t>(stack[--top])];
    if (n.axis < 0) {
      if (n.rank != except && bricks_[static_cast<std::size_t>(n.rank)].distance(x) < reach) out.push_back(n.rank);
      continue;
    }
    if (top + 2 > 128) throw Error("brick tree: too deep");
    if (x[n.axis] - reach < n.cut) stack[top++] = n.below;
    if (x[n.axis] + reach >= n.cut) stack[top++] = n.above;
  }
  std::sort(out.begin(), out.end());
}

std::vector<std::pair<int, double>> BrickTree::cuts() const {
  std::vector<std::pair<int, double>> out;
  for (const Node& n : nodes_) {
    if (n.axis >= 0) out.emplace_back(n.axis, n.cut);
  }
  return out;
}

}  // namespace helica
