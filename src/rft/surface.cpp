#include "rft/surface.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <fmt/format.h>

#include "core/error.hpp"
#include "io/config.hpp"

namespace helica {

FreeSurface FreeSurface::plane(double z) {
  if (!std::isfinite(z)) throw Error("free surface height must be finite");
  FreeSurface s;
  s.z0_ = z;
  return s;
}

FreeSurface FreeSurface::grid(double x0, double y0, double dx, double dy, int nx, int ny,
                              std::vector<double> values) {
  if (nx < 2 || ny < 2) throw Error(fmt::format("height field needs at least 2 x 2 nodes, got {} x {}", nx, ny));
  if (!(dx > 0.0) || !(dy > 0.0)) throw Error("height field spacing dx, dy must be > 0");
  if (values.size() != static_cast<std::size_t>(nx) * static_cast<std::size_t>(ny)) {
    throw Error(fmt::format("height field has {} values, expected {} x {}", values.size(), nx, ny));
  }
  FreeSurface s;
  s.x0_ = x0;
  s.y0_ = y0;
  s.dx_ = dx;
  s.dy_ = dy;
  s.nx_ = nx;
  s.ny_ = ny;
  s.h_ = std::move(values);
  return s;
}

double FreeSurface::height(double x, double y) const {
  if (nx_ == 0) return z0_;
  const double u = std::clamp((x - x0_) / dx_, 0.0, static_cast<double>(nx_ - 1));
  const double v = std::clamp((y - y0_) / dy_, 0.0, static_cast<double>(ny_ - 1));
  const int i = std::min(static_cast<int>(u), nx_ - 2);
  const int j = std::min(static_cast<int>(v), ny_ - 2);
  const double fu = u - i, fv = v - j;
  const auto at = [&](int ii, int jj) { return h_[static_cast<std::size_t>(jj) * nx_ + ii]; };
  return (1 - fu) * (1 - fv) * at(i, j) + fu * (1 - fv) * at(i + 1, j) +
         (1 - fu) * fv * at(i, j + 1) + fu * fv * at(i + 1, j + 1);
}

FreeSurface read_height_field_csv(const std::string& path, double x0, double y0, double dx,
                                  double dy) {
  std::ifstream in(path);
  if (!in) throw IoError(fmt::format("{}: cannot open height field file", path));
  std::vector<double> values;
  int nx = -1, ny = 0, line_no = 0;
  std::string line;
  while (std::getline(in, line)) {
    ++line_no;
    const auto first = line.find_first_not_of(" \t\r");
    if (first == std::string::npos || line[first] == '#') continue;
    std::stringstream ss(line);
    std::string cell;
    int count = 0;
    while (std::getline(ss, cell, ',')) {
      double v = 0.0;
      try {
        std::size_t used = 0;
        v = std::stod(cell, &used);
        if (cell.find_first_not_of(" \t\r", used) != std::string::npos) throw std::invalid_argument("");
      } catch (const std::exception&) {
        throw Error(fmt::format("{}:{}: column {}: '{}' is not a number (heights in m)", path,
                                line_no, count + 1, cell));
      }
      if (!std::isfinite(v)) throw Error(fmt::format("{}:{}: column {}: height must be finite", path, line_no, count + 1));
      values.push_back(v);
      ++count;
    }
    if (nx < 0) nx = count;
    if (count != nx) {
      throw Error(fmt::format("{}:{}: row has {} heights, the first row had {}", path, line_no, count, nx));
    }
    ++ny;
  }
  if (nx < 2 || ny < 2) {
    throw Error(fmt::format("{}: height field needs at least 2 rows of at least 2 heights", path));
  }
  return FreeSurface::grid(x0, y0, dx, dy, nx, ny, std::move(values));
}

FreeSurface read_free_surface(const ConfigTable& rft) {
  auto hf = rft.table("height_field");
  if (!hf) return FreeSurface::plane(rft.get_double("surface_z", 0.0));
  if (rft.has("surface_z")) {
    rft.fail("surface_z", "give either surface_z (a plane) or [rft.height_field], not both");
  }
  const std::string file = hf->require_string("file");
  const std::filesystem::path p(hf->get_path("file"));
  const double x0 = hf->get_double("x0", 0.0);
  const double y0 = hf->get_double("y0", 0.0);
  const double dx = hf->require_positive("dx");
  const double dy = hf->require_positive("dy");
  hf->finish();
  try {
    return read_height_field_csv(p.string(), x0, y0, dx, dy);
  } catch (const Error& e) {
    hf->fail("file", e.what());
  }
}

}  // namespace helica
