// STL import and export (ASCII and binary) so that users can bring CAD bodies and inspect what
// the generators made. Import welds identical vertices and rejects broken meshes with a reason.
#pragma once

#include <string>

#include "geometry/mesh.hpp"

namespace helica {

// Reads an STL file, ASCII or binary (detected: a file whose length is exactly
// 84 + 50 x the triangle count at byte 80 is binary, even if it starts with "solid").
// Coordinates are multiplied by scale (0.001 for CAD in millimetres) to give metres.
// Vertices with bit-identical coordinates are merged so that shared edges are shared in the
// mesh. Stored facet normals are ignored: the winding defines the outward side.
// Throws helica::Error naming the file and the reason for: a missing or unreadable file, a
// truncated binary file (size field disagrees with the file length), an ASCII syntax error
// (with its line), non-finite coordinates, zero-area triangles (repeated vertex, or twice the
// area below 1e-12 x the longest edge squared), an empty mesh, and a non-positive scale.
TriangleMesh read_stl(const std::string& path, double scale = 1.0);
// The same from the file's bytes; path names it in errors.
TriangleMesh parse_stl(const std::string& bytes, const std::string& path, double scale = 1.0);

// Bounds on a read mesh, in metres after its scale: coordinates within 1e4 m of the origin,
// every triangle with an edge of at least a nanometre and an area that is not a sliver's.
inline constexpr double kMaxMeshCoordinate = 1e4, kMinMeshEdge = 1e-9;
// Throws helica::Error naming the first triangle without area (also after a transform, which
// can collapse vertices that were distinct).
void check_triangles_have_area(const TriangleMesh& mesh, const std::string& path);

// Writes the mesh atomically (temporary file + rename). Binary stores float32 coordinates;
// ASCII prints 17 significant digits, so it round-trips doubles exactly.
void write_stl(const std::string& path, const TriangleMesh& mesh, bool binary = true);

}  // namespace helica
