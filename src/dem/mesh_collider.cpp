#include "dem/mesh_collider.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cassert>
#include <cmath>
#include <cstdint>
#include <tuple>

#include "core/error.hpp"

namespace helica {

namespace {

// Relative tolerances (of the sphere radius) of the contact rule; see the header.
constexpr double kCloserTolerance = 1e-9;
constexpr double kMergeTolerance = 1e-4;
constexpr double kOnSurface = 1e-12;

}  // namespace

MeshCollider::MeshCollider(const TriangleMesh& mesh) {
  if (mesh.triangles.empty()) throw Error("mesh collider: the mesh has no triangles");
  for (std::size_t i = 0; i < mesh.vertices.size(); ++i) {
    if (!mesh.vertices[i].allFinite()) {
      throw Error(fmt::format("mesh collider: vertex {} is not finite", i));
    }
  }
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
    for (std::uint32_t v : mesh.triangles[t]) {
      if (v >= mesh.vertices.size()) {
        throw Error(fmt::format("mesh collider: triangle {} uses vertex {} of {}", t, v,
                                mesh.vertices.size()));
      }
    }
  }
  Vec3 lo = mesh.vertices[mesh.triangles[0][0]], hi = lo;
  for (const auto& tri : mesh.triangles) {
    for (std::uint32_t v : tri) {
      lo = lo.cwiseMin(mesh.vertices[v]);
      hi = hi.cwiseMax(mesh.vertices[v]);
    }
  }
  const double diag = (hi - lo).norm();
  if (!(diag > 0)) throw Error("mesh collider: all vertices of the mesh coincide");

  // Weld by quantised position, so that adjacency also works for triangle soups (STL) and for
  // parts that were generated separately.
  const double quantum = 1e-9 * diag;
  using Key = std::tuple<long long, long long, long long>;
  auto key_of = [&](const Vec3& x) {
    return Key{std::llround((x.x() - lo.x()) / quantum), std::llround((x.y() - lo.y()) / quantum),
               std::llround((x.z() - lo.z()) / quantum)};
  };
  std::vector<std::pair<Key, std::uint32_t>> keyed(mesh.vertices.size());
  for (std::uint32_t i = 0; i < mesh.vertices.size(); ++i) keyed[i] = {key_of(mesh.vertices[i]), i};
  std::sort(keyed.begin(), keyed.end());
  std::vector<std::uint32_t> weld(mesh.vertices.size());
  std::uint32_t welded = 0;
  for (std::size_t i = 0; i < keyed.size(); ++i) {
    if (i > 0 && keyed[i].first != keyed[i - 1].first) ++welded;
    weld[keyed[i].second] = welded;
  }
  const std::uint32_t n_welded = welded + 1;

  const double min_area = 1e-14 * diag * diag;
  tris_.resize(mesh.triangles.size());
  // Construction-only data, kept out of Tri so that the narrow phase touches less memory.
  struct Cold {
    Vec3 lo, hi;                      // bounding box
    std::array<Vec3, 3> edge_dir;     // unit, corner k -> corner k + 1
    std::array<Vec3, 3> edge_inward;  // unit, in the plane, normal to edge k, into the triangle
  };
  std::vector<Cold> cold(mesh.triangles.size());
  std::vector<double> extents;
  extents.reserve(mesh.triangles.size());
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
    Tri& tr = tris_[t];
    tr.a = mesh.vertex(t, 0);
    tr.b = mesh.vertex(t, 1);
    tr.c = mesh.vertex(t, 2);
    const Vec3 cross = (tr.b - tr.a).cross(tr.c - tr.a);
    tr.degenerate = !(0.5 * cross.norm() > min_area);
    tr.normal = tr.degenerate ? Vec3::UnitZ() : Vec3(cross.normalized());
    Cold& co = cold[t];
    co.lo = tr.a.cwiseMin(tr.b).cwiseMin(tr.c);
    co.hi = tr.a.cwiseMax(tr.b).cwiseMax(tr.c);
    for (int k = 0; k < 3; ++k) tr.vertex[k] = weld[mesh.triangles[t][k]];
    const std::array<Vec3, 3> corner{tr.a, tr.b, tr.c};
    for (int k = 0; k < 3; ++k) {
      const Vec3 e = corner[(k + 1) % 3] - corner[k];
      co.edge_dir[k] = e.norm() > 0 ? Vec3(e.normalized()) : Vec3::Zero();
      co.edge_inward[k] = tr.normal.cross(co.edge_dir[k]);
    }
    if (!tr.degenerate) extents.push_back((co.hi - co.lo).maxCoeff());
  }
  if (extents.empty()) throw Error("mesh collider: every triangle of the mesh has zero area");

  vertex_tri_start_.assign(n_welded + 1, 0);
  for (const Tri& tr : tris_) {
    if (tr.degenerate) continue;
    for (std::uint32_t v : tr.vertex) ++vertex_tri_start_[v + 1];
  }
  for (std::uint32_t v = 0; v < n_welded; ++v) vertex_tri_start_[v + 1] += vertex_tri_start_[v];
  vertex_tris_.resize(vertex_tri_start_.back());
  {
    std::vector<std::uint32_t> fill(vertex_tri_start_.begin(), vertex_tri_start_.end() - 1);
    for (std::uint32_t t = 0; t < tris_.size(); ++t) {
      if (tris_[t].degenerate) continue;
      for (std::uint32_t v : tris_[t].vertex) vertex_tris_[fill[v]++] = t;
    }
  }

  edge_nb_start_.assign(3 * tris_.size() + 1, 0);
  for (int pass = 0; pass < 2; ++pass) {
    for (std::uint32_t t = 0; t < tris_.size(); ++t) {
      const Tri& tr = tris_[t];
      for (int k = 0; k < 3 && !tr.degenerate; ++k) {
        const std::uint32_t v0 = tr.vertex[k], v1 = tr.vertex[(k + 1) % 3];
        std::uint32_t found = 0;
        for (std::uint32_t s = vertex_tri_start_[v0]; s < vertex_tri_start_[v0 + 1]; ++s) {
          const std::uint32_t u = vertex_tris_[s];
          if (u == t) continue;
          for (int j = 0; j < 3; ++j) {
            const std::uint32_t a = tris_[u].vertex[j], b = tris_[u].vertex[(j + 1) % 3];
            if ((a == v0 && b == v1) || (a == v1 && b == v0)) {
              if (pass == 1)
                edge_nb_inward_[edge_nb_start_[3 * t + k] + found] = cold[u].edge_inward[j];
              ++found;
            }
          }
        }
        if (pass == 0) edge_nb_start_[3 * t + k + 1] = found;
      }
    }
    if (pass == 0) {
      for (std::size_t e = 0; e < 3 * tris_.size(); ++e) edge_nb_start_[e + 1] += edge_nb_start_[e];
      edge_nb_inward_.resize(edge_nb_start_.back());
    }
  }
  // Edges leaving each vertex, each once (a manifold fan lists every edge twice).
  vertex_edge_start_.assign(n_welded + 1, 0);
  {
    std::vector<std::vector<std::pair<std::uint32_t, Vec3>>> fan(n_welded);
    for (std::size_t t = 0; t < tris_.size(); ++t) {
      const Tri& tr = tris_[t];
      if (tr.degenerate) continue;
      for (int k = 0; k < 3; ++k) {
        const std::uint32_t v = tr.vertex[k];
        const std::uint32_t next = tr.vertex[(k + 1) % 3], prev = tr.vertex[(k + 2) % 3];
        const std::pair<std::uint32_t, Vec3> out_edges[2] = {
            {next, cold[t].edge_dir[k]}, {prev, -cold[t].edge_dir[(k + 2) % 3]}};
        for (const auto& e : out_edges) {
          const bool dup = std::any_of(fan[v].begin(), fan[v].end(),
                                       [&](const auto& f) { return f.first == e.first; });
          if (!dup) fan[v].push_back(e);
        }
      }
    }
    for (std::uint32_t v = 0; v < n_welded; ++v) {
      vertex_edge_start_[v + 1] = vertex_edge_start_[v] + static_cast<std::uint32_t>(fan[v].size());
    }
    vertex_edges_.reserve(vertex_edge_start_.back());
    for (const auto& f : fan) {
      for (const auto& e : f) vertex_edges_.push_back(e.second);
    }
  }
  planes_.resize(tris_.size());
  for (std::size_t t = 0; t < tris_.size(); ++t) {
    planes_[t] << tris_[t].normal, -tris_[t].normal.dot(tris_[t].a);
  }

  // Grid: cells about the median triangle size, so that a triangle sits in a few cells; grown
  // while a few huge triangles would make too many entries, which keeps memory O(triangles).
  // Only occupied cells are stored (sparse), so a spread-out mesh needs no coarser cells.
  std::nth_element(extents.begin(), extents.begin() + extents.size() / 2, extents.end());
  const double n = static_cast<double>(extents.size());
  cell_ = std::max(extents[extents.size() / 2], 1e-6 * diag);
  origin_ = lo;
  const Vec3 span = hi - lo;
  auto cell_range = [&](const Vec3& a, const Vec3& b, std::array<int, 3>& i0,
                        std::array<int, 3>& i1) {
    for (int k = 0; k < 3; ++k) {
      i0[k] =
          std::clamp(static_cast<int>(std::floor((a[k] - origin_[k]) / cell_)), 0, dims_[k] - 1);
      i1[k] =
          std::clamp(static_cast<int>(std::floor((b[k] - origin_[k]) / cell_)), 0, dims_[k] - 1);
    }
  };
  for (;;) {
    for (int k = 0; k < 3; ++k) {
      dims_[k] = std::max(1, static_cast<int>(std::ceil(span[k] / cell_)));
    }
    double insertions = 0;
    for (std::size_t t = 0; t < tris_.size(); ++t) {
      if (tris_[t].degenerate) continue;
      std::array<int, 3> i0, i1;
      cell_range(cold[t].lo, cold[t].hi, i0, i1);
      insertions +=
          static_cast<double>(i1[0] - i0[0] + 1) * (i1[1] - i0[1] + 1) * (i1[2] - i0[2] + 1);
    }
    if (insertions <= 32.0 * n + 1e6) break;
    cell_ *= 1.5;
  }
  // A triangle goes into the cells its box meets and its plane crosses (a cell holding a point
  // of the triangle always passes both), so tilted facets are not stored in every cell of
  // their box.
  const double half = 0.5 * cell_;
  std::vector<std::pair<std::uint64_t, std::uint32_t>> entries;
  for (std::uint32_t t = 0; t < tris_.size(); ++t) {
    const Tri& tr = tris_[t];
    if (tr.degenerate) continue;
    std::array<int, 3> i0, i1;
    cell_range(cold[t].lo, cold[t].hi, i0, i1);
    const double spread = half * tr.normal.cwiseAbs().sum() * (1 + 1e-9);
    for (int z = i0[2]; z <= i1[2]; ++z)
      for (int y = i0[1]; y <= i1[1]; ++y)
        for (int x = i0[0]; x <= i1[0]; ++x) {
          const Vec3 mid = origin_ + cell_ * Vec3(x + 0.5, y + 0.5, z + 0.5);
          if (std::abs(tr.normal.dot(mid - tr.a)) > spread + 1e-12 * diag) continue;
          entries.emplace_back(cell_key(x, y, z), t);
        }
  }
  std::sort(entries.begin(), entries.end());
  cell_tris_.resize(entries.size());
  cell_start_.clear();
  for (std::size_t e = 0; e < entries.size(); ++e) {
    if (e == 0 || entries[e].first != entries[e - 1].first) {
      cell_keys_.push_back(entries[e].first);
      cell_start_.push_back(static_cast<std::uint32_t>(e));
    }
    cell_tris_[e] = entries[e].second;
  }
  cell_start_.push_back(static_cast<std::uint32_t>(entries.size()));
  hash_bits_ = 4;
  while ((std::size_t{1} << hash_bits_) < 2 * cell_keys_.size()) ++hash_bits_;
  slots_.assign(std::size_t{1} << hash_bits_, kEmptySlot);
  const std::size_t mask = slots_.size() - 1;
  for (std::uint32_t i = 0; i < cell_keys_.size(); ++i) {
    std::size_t h = slot_of(cell_keys_[i]);
    while (slots_[h] != kEmptySlot) h = (h + 1) & mask;
    slots_[h] = i;
  }
}

std::uint64_t MeshCollider::cell_key(int x, int y, int z) const {
  return (static_cast<std::uint64_t>(z) * static_cast<std::uint64_t>(dims_[1]) +
          static_cast<std::uint64_t>(y)) *
             static_cast<std::uint64_t>(dims_[0]) +
         static_cast<std::uint64_t>(x);
}

std::size_t MeshCollider::slot_of(std::uint64_t key) const {
  // Fibonacci hashing: the top bits of key * 2^64 / golden ratio.
  return static_cast<std::size_t>((key * 0x9E3779B97F4A7C15ull) >> (64 - hash_bits_));
}

std::uint32_t MeshCollider::find_cell(std::uint64_t key) const {
  const std::size_t mask = slots_.size() - 1;
  for (std::size_t h = slot_of(key);; h = (h + 1) & mask) {
    const std::uint32_t i = slots_[h];
    if (i == kEmptySlot || cell_keys_[i] == key) return i;
  }
}

double MeshCollider::closest_point(std::uint32_t t, const Vec3& x, Vec3& p, int& feature,
                                   int& index) const {
  // Voronoi-region walk over the corners and edges (Ericson, Real-Time Collision Detection,
  // 5.1.5), with the face case done by projection onto the plane for an exact distance.
  const Tri& tr = tris_[t];
  if (tr.degenerate) {
    const Vec3* c[3] = {&tr.a, &tr.b, &tr.c};
    int k = 0;
    for (int j = 1; j < 3; ++j) {
      if ((*c[(j + 1) % 3] - *c[j]).squaredNorm() > (*c[(k + 1) % 3] - *c[k]).squaredNorm()) k = j;
    }
    const Vec3 e = *c[(k + 1) % 3] - *c[k];
    const double len2 = e.squaredNorm();
    const double s = len2 > 0 ? std::clamp(e.dot(x - *c[k]) / len2, 0.0, 1.0) : 0.0;
    p = *c[k] + s * e, feature = (s > 0 && s < 1) ? 1 : 2;
    index = feature == 1 ? k : (s > 0 ? (k + 1) % 3 : k);
    return (x - p).squaredNorm();
  }
  const Vec3 ab = tr.b - tr.a, ac = tr.c - tr.a, ap = x - tr.a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0 && d2 <= 0) {
    p = tr.a, feature = 2, index = 0;
    return ap.squaredNorm();
  }
  const Vec3 bp = x - tr.b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0 && d4 <= d3) {
    p = tr.b, feature = 2, index = 1;
    return bp.squaredNorm();
  }
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) {
    p = tr.a + (d1 / (d1 - d3)) * ab, feature = 1, index = 0;
    return (x - p).squaredNorm();
  }
  const Vec3 cp = x - tr.c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0 && d5 <= d6) {
    p = tr.c, feature = 2, index = 2;
    return cp.squaredNorm();
  }
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) {
    p = tr.a + (d2 / (d2 - d6)) * ac, feature = 1, index = 2;
    return (x - p).squaredNorm();
  }
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) {
    p = tr.b + ((d4 - d3) / ((d4 - d3) + (d5 - d6))) * (tr.c - tr.b), feature = 1, index = 1;
    return (x - p).squaredNorm();
  }
  const double h = tr.normal.dot(ap);
  p = x - h * tr.normal, feature = 0, index = 0;
  return h * h;
}

template <class F>
void MeshCollider::for_each_near(const Vec3& centre, double reach, F&& f) const {
  std::array<int, 3> i0, i1;
  for (int k = 0; k < 3; ++k) {
    const double a = std::floor((centre[k] - reach - origin_[k]) / cell_);
    const double b = std::floor((centre[k] + reach - origin_[k]) / cell_);
    if (b < 0 || a > dims_[k] - 1) return;  // misses the grid, and so every triangle
    i0[k] = static_cast<int>(std::max(a, 0.0));
    i1[k] = static_cast<int>(std::min(b, dims_[k] - 1.0));
  }
  const double reach2 = reach * reach;
  // A triangle point within reach lies in a cell within reach, and the triangle is stored in
  // that cell (it passes both insertion tests there), so farther cells can be skipped.
  auto gap = [&](double v, int i, int k) {
    const double lo = origin_[k] + i * cell_;
    const double hi = lo + cell_;
    return v < lo ? lo - v : (v > hi ? v - hi : 0.0);
  };
  for (int z = i0[2]; z <= i1[2]; ++z) {
    const double gz = gap(centre.z(), z, 2);
    for (int y = i0[1]; y <= i1[1]; ++y) {
      const double gy = gap(centre.y(), y, 1);
      for (int x = i0[0]; x <= i1[0]; ++x) {
        const double gx = gap(centre.x(), x, 0);
        if (gx * gx + gy * gy + gz * gz >= reach2) continue;
        const std::uint32_t c = find_cell(cell_key(x, y, z));
        if (c == kEmptySlot) continue;
        for (std::uint32_t s = cell_start_[c]; s < cell_start_[c + 1]; ++s) f(cell_tris_[s]);
      }
    }
  }
}

bool MeshCollider::strictly_closer_neighbour(std::uint32_t t, int feature, int index,
                                             const Vec3& centre, const Vec3& p, double tol) const {
  // Optimality of p on a neighbour U (convex): the distance cannot decrease along any direction
  // from p into U. For an edge that is U's inward edge normal; for a vertex, U's two edges
  // leaving it, i.e. every edge of the fan. A neighbour that fails this is strictly closer
  // somewhere.
  const Vec3 to_centre = centre - p;
  if (feature == 1) {
    const std::uint32_t e = 3 * t + static_cast<std::uint32_t>(index);
    for (std::uint32_t s = edge_nb_start_[e]; s < edge_nb_start_[e + 1]; ++s) {
      if (to_centre.dot(edge_nb_inward_[s]) > tol) return true;
    }
    return false;
  }
  const std::uint32_t v = tris_[t].vertex[index];
  for (std::uint32_t s = vertex_edge_start_[v]; s < vertex_edge_start_[v + 1]; ++s) {
    if (to_centre.dot(vertex_edges_[s]) > tol) return true;
  }
  return false;
}

void MeshCollider::consider(std::uint32_t t, const Vec3& centre, double radius,
                            std::vector<MeshContact>& out) const {
  const double r2 = radius * radius;
  Vec3 p;
  int feature, index;
  const double d2 = closest_point(t, centre, p, feature, index);
  if (!(d2 < r2)) return;
  if (feature != 0 &&
      strictly_closer_neighbour(t, feature, index, centre, p, kCloserTolerance * radius)) {
    return;
  }
  const double d = std::sqrt(d2);
  MeshContact m;
  m.point = p;
  m.overlap = radius - d;
  m.triangle = t;
  m.feature = feature;
  m.normal = d > kOnSurface * radius ? Vec3((centre - p) / d) : tris_[t].normal;
  const double merge = kMergeTolerance * radius;
  for (MeshContact& kept : out) {
    if ((kept.point - p).squaredNorm() < merge * merge) {
      if (std::tie(m.feature, m.triangle) < std::tie(kept.feature, kept.triangle)) kept = m;
      return;
    }
  }
  out.push_back(m);
}

void MeshCollider::query(const Vec3& centre, double radius, std::vector<MeshContact>& out) const {
  out.clear();
  if (!(radius > 0)) return;
  const double r2 = radius * radius;
  // Triangles come once per cell that holds them; a small open-addressing set on the stack
  // skips the repeats (if it fills up, repeats are merged as coincident contacts anyway).
  constexpr std::size_t kSlots = 256;
  std::array<std::uint32_t, kSlots> seen;
  seen.fill(UINT32_MAX);
  std::size_t seen_count = 0;
  const Eigen::Vector4d c4(centre.x(), centre.y(), centre.z(), 1.0);
  for_each_near(centre, radius, [&](std::uint32_t t) {
    const double h = planes_[t].dot(c4);
    if (h * h >= r2) return;
    if (seen_count < kSlots / 2) {
      std::size_t slot = (t * 2654435761u) % kSlots;
      while (seen[slot] != UINT32_MAX && seen[slot] != t) slot = (slot + 1) % kSlots;
      if (seen[slot] == t) return;
      seen[slot] = t;
      ++seen_count;
    }
    consider(t, centre, radius, out);
  });
}

void MeshCollider::query(const Vec3& centre, double radius, std::span<const std::uint32_t> cached,
                         std::vector<MeshContact>& out) const {
  out.clear();
  if (!(radius > 0)) return;
  const double r2 = radius * radius;
  const Eigen::Vector4d c4(centre.x(), centre.y(), centre.z(), 1.0);
  // Only the plane is read for most listed triangles (the grid, so candidates(), holds no
  // zero-area ones): the per-triangle record is touched for those near the plane.
  for (std::uint32_t t : cached) {
    assert(t < tris_.size() && !tris_[t].degenerate);
    const double h = planes_[t].dot(c4);
    if (h * h < r2) consider(t, centre, radius, out);
  }
}

void MeshCollider::candidates(const Vec3& centre, double reach,
                              std::vector<std::uint32_t>& out) const {
  out.clear();
  if (!(reach > 0)) return;
  const double r2 = reach * reach;
  const Eigen::Vector4d c4(centre.x(), centre.y(), centre.z(), 1.0);
  for_each_near(centre, reach, [&](std::uint32_t t) {
    const double h = planes_[t].dot(c4);
    if (h * h >= r2) return;
    Vec3 p;
    int feature, index;
    if (closest_point(t, centre, p, feature, index) < r2) out.push_back(t);
  });
  std::sort(out.begin(), out.end());
  out.erase(std::unique(out.begin(), out.end()), out.end());
}

}  // namespace helica
