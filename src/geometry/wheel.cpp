#include "geometry/wheel.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

#include "core/error.hpp"
#include "geometry/primitives.hpp"
#include "io/config.hpp"

namespace helica {

const char* to_string(GrouserType g) {
  switch (g) {
    case GrouserType::none:
      return "none";
    case GrouserType::straight:
      return "straight";
    case GrouserType::bihelix:
      return "bihelix";
  }
  return "?";
}

namespace {

double blade_length(const WheelParams& w) {
  return w.bihelix_blade_length > 0.0 ? w.bihelix_blade_length : w.width;
}

// Width of a grouser's cross-section along the rim tangent, in a plane of constant y: a
// slanted bihelix blade must be wider there to keep its normal thickness.
double tangential_thickness(const WheelParams& w) {
  if (w.grousers != GrouserType::bihelix) return w.grouser_thickness;
  return w.grouser_thickness / std::cos(bihelix_helix_angle_rad(w));
}

}  // namespace

double bihelix_wrap_rad(const WheelParams& w) {
  const double half = 0.5 * blade_length(w);
  const double axial = 0.5 * (w.width - w.bihelix_band_width);
  return std::sqrt(std::max(0.0, half * half - axial * axial)) / w.radius();
}

double bihelix_helix_angle_rad(const WheelParams& w) {
  const double axial = 0.5 * (w.width - w.bihelix_band_width);
  return std::atan2(w.radius() * bihelix_wrap_rad(w), axial);
}

int wheel_width_segments(const WheelParams& w) {
  if (w.width_segments > 0) return w.width_segments;
  const double facet = 2.0 * kPi * w.radius() / w.circumferential_segments;
  return std::max(1, static_cast<int>(std::ceil(w.width / (4.0 * facet) - 1e-9)));
}

double grouser_root_depth(const WheelParams& w) {
  // Clear the rim polygon's facet sag (and the corner of a flat plate on a curved rim) with
  // margin, but stay a small fraction of the grouser.
  const double R = w.radius();
  const double t = tangential_thickness(w);
  const double sag =
      R * (1.0 - std::cos(kPi / std::max(w.circumferential_segments, 3))) + t * t / (8.0 * R);
  return std::min(0.5 * w.grouser_height, std::max(0.25 * w.grouser_thickness, 3.0 * sag));
}

std::optional<ParamProblem> check_wheel(const WheelParams& w) {
  auto bad = [](const char* key, std::string why) { return ParamProblem{key, std::move(why)}; };
  if (!(w.diameter > 0.0) || !std::isfinite(w.diameter)) return bad("diameter", "must be > 0");
  if (!(w.width > 0.0) || !std::isfinite(w.width)) return bad("width", "must be > 0");
  if (w.circumferential_segments < 8 || w.circumferential_segments > 100000)
    return bad("circumferential_segments",
               fmt::format("must be 8..100000, got {}", w.circumferential_segments));
  if (w.width_segments < 0 || w.width_segments > 100000)
    return bad("width_segments",
               fmt::format("must be 0 (automatic) or 1..100000, got {}", w.width_segments));
  {
    // As for screws: a wheel of tens of millions of triangles is a slip in its size.
    const double facet = 2.0 * kPi * 0.5 * w.diameter / w.circumferential_segments;
    const double across = w.width_segments > 0 ? w.width_segments : std::ceil(w.width / (4.0 * facet));
    const double triangles = 4.0 * w.circumferential_segments * (across + 2);
    if (!(triangles <= kMaxGeneratedTriangles))
      return bad("width", fmt::format("{} m wide at {} m diameter makes about {:.3g} triangles, more than the {:.0e} "
                                      "a generated body may have",
                                      w.width, w.diameter, triangles, kMaxGeneratedTriangles));
  }
  if (w.grousers == GrouserType::none) return std::nullopt;
  if (w.grouser_count < 1 || w.grouser_count > 1000)
    return bad("grouser_count", fmt::format("must be 1..1000, got {}", w.grouser_count));
  if (!(w.grouser_height > 0.0) || !std::isfinite(w.grouser_height))
    return bad("grouser_height",
               fmt::format("must be > 0 for grousers = \"{}\"", to_string(w.grousers)));
  if (!(w.grouser_thickness > 0.0)) return bad("grouser_thickness", "must be > 0");
  if (w.grousers == GrouserType::bihelix) {
    // The band keeps the two halves apart, so they never share a face.
    if (!(w.bihelix_band_width > 0.0 && w.bihelix_band_width < w.width))
      return bad("bihelix_band_width",
                 fmt::format("must be in (0, width = {}), got {}", w.width, w.bihelix_band_width));
    if (!(w.bihelix_blade_length >= 0.0))
      return bad("bihelix_blade_length", "must be >= 0 (0 = width)");
    const double span = w.width - w.bihelix_band_width;
    if (blade_length(w) < span)
      return bad(
          "bihelix_blade_length",
          fmt::format("{} m is shorter than the axial span width - band = {} m it must cover",
                      blade_length(w), span));
    if (bihelix_wrap_rad(w) >= kPi)
      return bad("bihelix_blade_length",
                 "makes each half wrap half a turn or more around the wheel");
  }
  const double pitch_arc = 2.0 * kPi * w.radius() / w.grouser_count;
  const double along_rim = tangential_thickness(w);
  if (!(along_rim < 0.5 * pitch_arc))
    return bad(
        "grouser_count",
        fmt::format(
            "{} grousers {:.4g} m thick (along the rim) leave no gap: the rim arc per grouser "
            "is {:.4g} m and grousers may fill at most half of it",
            w.grouser_count, along_rim, pitch_arc));
  return std::nullopt;
}

WheelParams read_wheel(const ConfigTable& t) {
  WheelParams w;
  w.name = t.get_string("name", "");
  w.diameter = t.require_positive("diameter");
  w.width = t.require_positive("width");
  const std::string type = t.get_string("grousers", "none");
  if (type == "none")
    w.grousers = GrouserType::none;
  else if (type == "straight")
    w.grousers = GrouserType::straight;
  else if (type == "bihelix")
    w.grousers = GrouserType::bihelix;
  else
    t.fail("grousers", "must be \"none\", \"straight\" or \"bihelix\", got \"" + type + "\"");
  w.circumferential_segments =
      t.get_int_in_range("circumferential_segments", w.circumferential_segments, 8, 100000);
  w.width_segments = t.get_int_in_range("width_segments", 0, 0, 100000);
  if (w.grousers == GrouserType::none) {
    for (const char* key : {"grouser_count", "grouser_height", "grouser_thickness",
                            "bihelix_band_width", "bihelix_blade_length"})
      if (t.has(key))
        t.fail(key,
               "is not used with grousers = \"none\" (set grousers = \"straight\" or \"bihelix\")");
  } else {
    // data/wheels.csv: the G designs have 14 straight grousers, the B designs 4 windings.
    w.grouser_count =
        t.get_int_in_range("grouser_count", w.grousers == GrouserType::straight ? 14 : 4, 1, 1000);
    w.grouser_height = t.require_positive("grouser_height");
    w.grouser_thickness = t.get_positive("grouser_thickness", w.grouser_thickness);
    if (w.grousers == GrouserType::bihelix) {
      w.bihelix_band_width = t.get_double("bihelix_band_width", w.width / 7.0);
      w.bihelix_blade_length = t.get_double("bihelix_blade_length", 0.0);
    } else {
      for (const char* key : {"bihelix_band_width", "bihelix_blade_length"})
        if (t.has(key)) t.fail(key, "is only used with grousers = \"bihelix\"");
    }
  }
  if (auto p = check_wheel(w)) t.fail(p->key, p->reason);
  t.finish();
  return w;
}

namespace {

Vec3 radial(double psi) { return Vec3(std::sin(psi), 0.0, std::cos(psi)); }
Vec3 tangent(double psi) { return Vec3(std::cos(psi), 0.0, -std::sin(psi)); }

// A grouser as a lattice solid: i along the blade, j from root (sunk into the rim) to tip, k
// across its thickness. Cross-sections are rectangles in planes of constant y, centred on the
// curve (psi(i), y(i)), so the ends are flat at their y.
TriangleMesh make_grouser(const WheelParams& w, int ni, double psi0, double dpsi, double y0,
                          double y1) {
  const double r_in = w.radius() - grouser_root_depth(w);
  const double r_out = w.radius() + w.grouser_height;
  const double t = tangential_thickness(w);
  return make_lattice_solid(ni, 1, 1, [&](int i, int j, int k) {
    const double u = static_cast<double>(i) / ni;
    const double psi = psi0 + dpsi * u;
    const double y = y0 + (y1 - y0) * u;
    return Vec3((j == 0 ? r_in : r_out) * radial(psi) + (k - 0.5) * t * tangent(psi) +
                Vec3(0.0, y, 0.0));
  });
}

}  // namespace

WheelParts make_wheel_parts(const WheelParams& w) {
  if (auto p = check_wheel(w))
    throw Error(
        fmt::format("wheel{}: {}: {}", w.name.empty() ? "" : " " + w.name, p->key, p->reason));
  WheelParts parts;
  const double R = w.radius(), hw = 0.5 * w.width;
  const int rows = wheel_width_segments(w);
  const double row = w.width / rows;
  std::vector<std::array<double, 2>> profile = {{0.0, -hw}};
  extend_profile(profile, {R, -hw}, row);  // side discs in rings, not one fan of long slivers
  for (int r = 1; r <= rows; ++r) profile.push_back({R, -hw + row * r});
  extend_profile(profile, {0.0, hw}, row);
  parts.rim = make_revolved_solid(profile, w.circumferential_segments);
  // Turn the z-axis solid onto the +y axle: (x, y, z) -> (x, z, -y) is a proper rotation.
  const Mat3 z_to_y = (Mat3() << 1, 0, 0, 0, 0, 1, 0, -1, 0).finished();
  parts.rim.transform(z_to_y, Vec3::Zero());

  const int n = w.grouser_count;
  if (w.grousers == GrouserType::straight) {
    for (int g = 0; g < n; ++g)
      parts.grousers.push_back(make_grouser(w, rows, 2.0 * kPi * g / n, 0.0, -hw, hw));
  } else if (w.grousers == GrouserType::bihelix) {
    const double wrap = bihelix_wrap_rad(w);
    const double band = 0.5 * w.bihelix_band_width;
    const int ni = std::max(
        1, static_cast<int>(std::ceil(wrap * w.circumferential_segments / (2.0 * kPi) - 1e-9)));
    for (int g = 0; g < n; ++g) {
      const double psi0 = 2.0 * kPi * g / n;
      // Outer ends trail (smaller psi) on both halves: the mirror images of each other in y.
      parts.grousers.push_back(make_grouser(w, ni, psi0, -wrap, -band, -hw));
      parts.grousers.push_back(make_grouser(w, ni, psi0, -wrap, band, hw));
    }
  }
  return parts;
}

TriangleMesh make_wheel_mesh(const WheelParams& w) {
  WheelParts parts = make_wheel_parts(w);
  TriangleMesh m = std::move(parts.rim);
  for (const auto& g : parts.grousers) m.append(g);
  return m;
}

}  // namespace helica
