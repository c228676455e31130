// Free surface of the granular bed for RFT: a horizontal plane z = surface_z, or a height field
// z = h(x, y) on a regular grid (bilinear between nodes), read from a CSV grid file.
#pragma once

#include <string>
#include <vector>

#include "core/types.hpp"

namespace helica {

class ConfigTable;

class FreeSurface {
 public:
  static FreeSurface plane(double z);
  // values[j * nx + i] is the height at (x0 + i dx, y0 + j dy); nx, ny >= 2, dx, dy > 0.
  static FreeSurface grid(double x0, double y0, double dx, double dy, int nx, int ny,
                          std::vector<double> values);

  // Surface height above (x, y). Outside the grid the nearest edge value is used, so a body
  // that runs off the mapped patch sees a level continuation rather than a cliff.
  double height(double x, double y) const;
  // Depth of a point below the surface (positive when submerged).
  double depth(const Vec3& p) const { return height(p.x(), p.y()) - p.z(); }

  bool is_plane() const { return nx_ == 0; }
  double plane_z() const { return z0_; }
  // Grid description for reports; zero for a plane.
  int nx() const { return nx_; }
  int ny() const { return ny_; }

 private:
  double z0_ = 0.0;
  double x0_ = 0.0, y0_ = 0.0, dx_ = 1.0, dy_ = 1.0;
  int nx_ = 0, ny_ = 0;
  std::vector<double> h_;
};

// CSV grid: '#' comment lines and blank lines ignored; every other line is one row of heights
// in metres (row j = y0 + j dy, column i = x0 + i dx). All rows must have the same length.
// Throws naming file, line and reason.
FreeSurface read_height_field_csv(const std::string& path, double x0, double y0, double dx,
                                  double dy);

// From the [rft] table: `surface_z` (m, default 0) for a plane, or a sub-table
// [rft.height_field] with file (relative to the config file that gives it), x0, y0, dx, dy. Not both.
FreeSurface read_free_surface(const ConfigTable& rft_table);

}  // namespace helica
