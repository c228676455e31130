// Sphere-triangle-mesh contact detection for DEM mesh boundaries: exact closest points, one
// contact per touching region (no double counting across shared edges), uniform-grid broad phase.
#pragma once

#include <array>
#include <cstdint>
#include <span>
#include <vector>

#include "core/types.hpp"
#include "geometry/mesh.hpp"

namespace helica {

struct MeshContact {
  Vec3 point;      // closest point on the mesh (body frame)
  Vec3 normal;     // unit, from the mesh surface towards the sphere centre (body frame)
  double overlap;  // radius - distance, in (0, radius]
  std::uint32_t triangle;
  int feature;  // 0 face, 1 edge, 2 vertex (where on `triangle` the point lies)
};

// Contact rule (docs/dem_mesh.md). Every triangle within `radius` of the centre yields its
// exact closest point p and distance d. A sphere touches a surface where the distance over the
// surface has a local minimum, so:
//  - a face point (inside a triangle) is always kept;
//  - an edge or vertex point p of triangle T is kept only if no triangle U sharing that edge
//    or vertex (after welding coincident vertices) gets closer to the centre when one moves
//    from p into U (directional derivative of the distance below -1e-9 radius per unit
//    length, along U's inward edge normal or along U's edges leaving the vertex). The
//    distance to a triangle is convex on it, so such a U is strictly closer elsewhere (p is
//    no minimum and is dropped); otherwise U's closest point is p itself (same region);
//  - kept contacts whose points coincide (within 1e-4 radius) are merged into one: the one
//    with the lowest feature number, then the lowest triangle index.
// Hence a sphere on a flat or smooth triangulated surface, or on a convex edge or vertex shared
// by many triangles, gives one contact; a concave corner (two genuinely different faces, or
// overlapping separate parts such as blade and hub) gives one per face. The deepest contact is
// never dropped (nothing is closer than it), so a touching sphere always gets a contact.
//
// Back faces: distances are unsigned and the normal is (centre - p) / d, as in LIGGGHTS, so an
// open surface (a zero-thickness blade) pushes from both sides and winding does not matter.
// A centre that has crossed the surface of a closed solid is therefore pushed further in: the
// engine must keep overlaps well below the radius (its max_overlap_ratio check) so that never
// happens. When the centre lies on the surface (d below 1e-12 radius) the triangle's normal is
// used.
//
// Limitations: adjacency comes from shared (welded) vertices, so a T-junction (a vertex lying
// on another triangle's edge) can give a second contact at an edge; zero-area triangles are
// ignored (they have no face, and their edges are edges of their neighbours).
class MeshCollider {
 public:
  // Precomputes per-triangle data, welds vertices (within 1e-9 of the mesh size) for the
  // adjacency, and builds the grid. Throws helica::Error for an empty mesh or non-finite vertices.
  explicit MeshCollider(const TriangleMesh& mesh_in_body_frame);

  // All contacts of a sphere (centre in the BODY frame) with the mesh, one per touching region;
  // replaces the contents of `out`. Cost O(triangles near the sphere); thread-safe.
  void query(const Vec3& centre, double radius, std::vector<MeshContact>& out) const;
  // Triangles of non-zero area whose exact distance to the centre is below `reach`, once each,
  // in ascending index order; replaces the contents of `out`. For caching candidate lists.
  void candidates(const Vec3& centre, double reach, std::vector<std::uint32_t>& out) const;
  // query() restricted to a cached candidate list: the same contacts as query() as long as
  // `cached` holds every triangle within `radius` of `centre`, e.g. candidates(c0, radius +
  // skin) while the centre, measured in the BODY frame (grain motion and body rotation
  // together), stays within skin of c0. Costs only the narrow phase on the listed triangles.
  // `cached` must come from candidates() of this collider (indices valid, no zero-area ones).
  void query(const Vec3& centre, double radius, std::span<const std::uint32_t> cached,
             std::vector<MeshContact>& out) const;

  std::size_t triangle_count() const { return tris_.size(); }
  // Broad-phase diagnostics: grid cell edge (m), cells, and stored (cell, triangle) entries.
  double cell_size() const { return cell_; }
  std::size_t grid_cells() const { return cell_keys_.size(); }  // occupied cells
  std::size_t grid_entries() const { return cell_tris_.size(); }

  // Exact closest point of triangle t to x; returns the squared distance and sets `feature`
  // (0 face, 1 edge, 2 vertex) and `index` (edge k joins corners k and k+1 mod 3; vertex k is
  // corner k; 0 for a face). Public so that tests can brute-force against it. A zero-area
  // triangle (never reported by query) is treated as its longest edge.
  double closest_point(std::uint32_t t, const Vec3& x, Vec3& p, int& feature, int& index) const;

 private:
  struct Tri {
    Vec3 a, b, c;                         // corners
    Vec3 normal;                          // unit, from the winding
    std::array<std::uint32_t, 3> vertex;  // welded vertex ids
    bool degenerate;                      // zero area: left out of the grid
  };
  // Calls f(t) for every non-degenerate triangle stored in a grid cell that lies within
  // `reach` of `centre` (a triangle may come more than once, from several cells).
  template <class F>
  void for_each_near(const Vec3& centre, double reach, F&& f) const;
  // Narrow phase and contact rule for triangle t, merging into out.
  void consider(std::uint32_t t, const Vec3& centre, double radius,
                std::vector<MeshContact>& out) const;
  bool strictly_closer_neighbour(std::uint32_t t, int feature, int index, const Vec3& centre,
                                 const Vec3& p, double tol) const;

  std::vector<Tri> tris_;
  // Welded-vertex -> incident triangles (CSR), and for every triangle edge (3 t + k) the other
  // triangles sharing it, with their local edge index (CSR).
  std::vector<std::uint32_t> vertex_tri_start_, vertex_tris_;
  // Hot data of the narrow phase, contiguous: per triangle its plane (unit normal, offset
  // -normal . a); per triangle edge (3 t + k) the inward edge normals of the other triangles
  // sharing it; per welded vertex the unit directions of the edges leaving it.
  std::vector<Eigen::Vector4d> planes_;
  std::vector<std::uint32_t> edge_nb_start_;
  std::vector<Vec3> edge_nb_inward_;
  std::vector<std::uint32_t> vertex_edge_start_;
  std::vector<Vec3> vertex_edges_;
  // Sparse uniform grid over the mesh's bounding box: the occupied cells' keys (x-fastest
  // linear index) in ascending order with their triangles (CSR), and an open-addressing hash
  // table from key to position.
  static constexpr std::uint32_t kEmptySlot = UINT32_MAX;
  std::uint64_t cell_key(int x, int y, int z) const;
  std::size_t slot_of(std::uint64_t key) const;
  std::uint32_t find_cell(std::uint64_t key) const;  // kEmptySlot when the cell is empty
  Vec3 origin_ = Vec3::Zero();
  double cell_ = 1.0;
  std::array<int, 3> dims_{1, 1, 1};
  std::vector<std::uint64_t> cell_keys_;
  std::vector<std::uint32_t> cell_start_, cell_tris_;
  std::vector<std::uint32_t> slots_;
  int hash_bits_ = 4;
};

}  // namespace helica
