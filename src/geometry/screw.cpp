#include "geometry/screw.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

#include "core/error.hpp"
#include "core/units.hpp"
#include "geometry/primitives.hpp"
#include "io/config.hpp"

namespace helica {

namespace {

double pitch_per_radian(const ScrewParams& s) { return s.pitch / (2.0 * kPi); }

double cone_radius(const ScrewParams& s) {
  return s.nose_cone_radius > 0.0 ? s.nose_cone_radius : s.inner_radius;
}

// Antiderivative of sqrt(p'^2 + r^2) in r.
double area_antiderivative(double pp, double r) {
  const double q = std::sqrt(pp * pp + r * r);
  return 0.5 * (r * q + pp * pp * std::log(r + q));
}

}  // namespace

std::optional<ParamProblem> check_screw(const ScrewParams& s) {
  auto bad = [](const char* key, std::string why) { return ParamProblem{key, std::move(why)}; };
  if (!(s.pitch > 0.0) || !std::isfinite(s.pitch)) return bad("pitch", "must be > 0");
  if (!(s.outer_radius > 0.0) || !std::isfinite(s.outer_radius))
    return bad("outer_radius", "must be > 0");
  if (!(s.length > 0.0) || !std::isfinite(s.length)) return bad("length", "must be > 0");
  if (!(s.inner_radius > 0.0) || !(s.inner_radius < s.outer_radius))
    return bad("inner_radius", fmt::format("must be in (0, outer_radius = {}), got {}",
                                           s.outer_radius, s.inner_radius));
  if (s.blades < 1 || s.blades > 64)
    return bad("blades", fmt::format("must be 1..64, got {}", s.blades));
  if (!(s.blade_thickness > 0.0)) return bad("blade_thickness", "must be > 0");
  if (s.segments_per_turn < 8 || s.segments_per_turn > 100000)
    return bad("segments_per_turn", fmt::format("must be 8..100000, got {}", s.segments_per_turn));
  if (s.radial_segments < 1 || s.radial_segments > 10000)
    return bad("radial_segments", fmt::format("must be 1..10000, got {}", s.radial_segments));
  if (!(s.nose_cone_length >= 0.0)) return bad("nose_cone_length", "must be >= 0");
  if (!(s.nose_cone_radius >= 0.0) || s.nose_cone_radius > s.outer_radius)
    return bad("nose_cone_radius",
               fmt::format("must be in [0, outer_radius = {}]", s.outer_radius));
  if (s.nose_cone_length == 0.0 && s.nose_cone_radius > 0.0)
    return bad("nose_cone_radius", "is set but nose_cone_length is 0 (no cone)");
  if (s.nose_cone_length > 0.0 && !(cone_radius(s) > 0.0))
    return bad("nose_cone_radius", "must be > 0 when there is a nose cone");
  // A mesh of tens of millions of triangles is no body a DEM run can resolve; it is a slip in
  // length or pitch (a 1000 m screw), refused before its triangles are made.
  const double triangles = s.blades * (s.length / s.pitch + 1) * s.segments_per_turn * (4.0 * s.radial_segments + 8);
  if (!(triangles <= kMaxGeneratedTriangles))
    return bad("length", fmt::format("{} m at pitch {} m with {} blades and {} x {} segments per turn makes about "
                                     "{:.3g} triangles, more than the {:.0e} a generated body may have",
                                     s.length, s.pitch, s.blades, s.segments_per_turn, s.radial_segments, triangles,
                                     kMaxGeneratedTriangles));
  // Thickness is normal to the blade; near the axis the blade is steep, so its axial
  // thickness t sqrt(p'^2 + r^2) / r grows and neighbouring blades would fuse.
  const double gap = s.pitch / s.blades;
  const double a_root = blade_axial_thickness(s, blade_root_radius(s));
  if (!(a_root < gap))
    return bad(
        "blade_thickness",
        fmt::format("{} m is too thick for this hub: at the blade root the axial thickness is "
                    "{:.4g} m, not less than the axial gap pitch/blades = {:.4g} m between blades "
                    "(increase inner_radius or reduce blade_thickness)",
                    s.blade_thickness, a_root, gap));
  return std::nullopt;
}

ScrewParams read_screw(const ConfigTable& t) {
  ScrewParams s;
  s.name = t.get_string("name", "");
  s.pitch = t.require_positive("pitch");
  s.outer_radius = t.require_positive("outer_radius");
  s.length = t.require_positive("length");
  // No hub size is given for P4/P6/P8; a 1 cm hub on a 5 cm screw is our assumption.
  s.inner_radius = t.get_positive("inner_radius", s.outer_radius / 5.0);
  s.blades = t.get_int_in_range("blades", s.blades, 1, 64);
  s.blade_thickness = t.get_positive("blade_thickness", s.blade_thickness);
  const std::string hand = t.get_string("handedness", "right");
  if (hand != "right" && hand != "left")
    t.fail("handedness", "must be \"right\" or \"left\", got \"" + hand + "\"");
  s.right_handed = hand == "right";
  s.hub = t.get_bool("hub", s.hub);
  s.nose_cone_length = t.get_double("nose_cone_length", 0.0);
  s.nose_cone_radius = t.get_double("nose_cone_radius", 0.0);
  s.segments_per_turn = t.get_int_in_range("segments_per_turn", s.segments_per_turn, 8, 100000);
  s.radial_segments = t.get_int_in_range("radial_segments", s.radial_segments, 1, 10000);
  if (auto p = check_screw(s)) t.fail(p->key, p->reason);
  t.finish();
  return s;
}

double helix_angle_deg(const ScrewParams& s) {
  return rad_to_deg(std::atan(2.0 * kPi * s.outer_radius / s.pitch));
}

Vec3 helicoid_normal(double pitch, double r, double theta) {
  const double pp = pitch / (2.0 * kPi);
  return Vec3(pp * std::sin(theta), -pp * std::cos(theta), r) / std::sqrt(pp * pp + r * r);
}

double helicoid_area(double pitch, double r1, double r2, double dtheta) {
  const double pp = pitch / (2.0 * kPi);
  return dtheta * (area_antiderivative(pp, r2) - area_antiderivative(pp, r1));
}

double screw_blade_area(const ScrewParams& s) {
  const double dtheta = s.length / pitch_per_radian(s);
  return s.blades * helicoid_area(s.pitch, s.inner_radius, s.outer_radius, dtheta);
}

double screw_solid_volume(const ScrewParams& s) {
  double v = s.blade_thickness * screw_blade_area(s);
  if (s.hub) v += kPi * s.inner_radius * s.inner_radius * s.length;
  if (s.nose_cone_length > 0.0)
    v += kPi * cone_radius(s) * cone_radius(s) * s.nose_cone_length / 3.0;
  return v;
}

double blade_axial_thickness(const ScrewParams& s, double r) {
  const double pp = pitch_per_radian(s);
  return s.blade_thickness * std::sqrt(pp * pp + r * r) / r;
}

double blade_root_radius(const ScrewParams& s) {
  if (!s.hub) return s.inner_radius;
  // Deep enough to clear the facet sag of the hub polygon, shallow enough that the hidden
  // overlap stays small next to the blade.
  const double sag = s.inner_radius * (1.0 - std::cos(kPi / std::max(s.segments_per_turn, 3)));
  const double depth =
      std::min(std::max(std::min(0.25 * s.blade_thickness, 0.1 * s.inner_radius), 4.0 * sag),
               0.5 * s.inner_radius);
  return s.inner_radius - depth;
}

namespace {

void require_valid(const ScrewParams& s) {
  if (auto p = check_screw(s))
    throw Error(
        fmt::format("screw{}: {}: {}", s.name.empty() ? "" : " " + s.name, p->key, p->reason));
}

// Radius of grid line i of n between r0 and r1, graded so that the helicoid normal, whose angle
// from the tangential direction is atan(r / p'), turns by the same angle across every segment:
// planar facets then deviate from the true normal by the same small amount at root and tip,
// where uniform spacing would concentrate the error next to the hub.
double graded_radius(const ScrewParams& s, double r0, double r1, int i, int n) {
  const double pp = pitch_per_radian(s);
  const double g0 = std::atan(r0 / pp), g1 = std::atan(r1 / pp);
  if (i == 0) return r0;
  if (i == n) return r1;
  return pp * std::tan(g0 + (g1 - g0) * i / n);
}

int axial_segments(const ScrewParams& s) {
  return std::max(2, static_cast<int>(std::ceil(s.segments_per_turn * s.length / s.pitch - 1e-9)));
}

// Blade k as a lattice solid: i across the blade (root to tip), j along it, k through the
// thickness from the bottom face (the side the helicoid normal points away from) to the top. Each
// face is the mid-helicoid shifted axially by -/+ a(r)/2; a z-shifted helicoid is the same helicoid
// turned, so the faces keep the helicoid's normals to first order in the thickness. Both faces are
// sampled on the same z levels, which makes the ends exactly flat at z = +-length/2.
TriangleMesh make_blade_solid(const ScrewParams& s, int blade) {
  const double pp = pitch_per_radian(s);
  const double phase = 2.0 * kPi * blade / s.blades;
  const double r0 = blade_root_radius(s);
  const int ni = s.radial_segments, nj = axial_segments(s);
  // Across the thickness the blade spans an angle a(r) / p' (largest at the root); split it so
  // that the tip and root faces follow their cylinders as closely as the rest of the mesh.
  const double widest =
      std::max(blade_axial_thickness(s, r0), blade_axial_thickness(s, s.outer_radius)) / pp;
  const int nk =
      std::max(1, static_cast<int>(std::ceil(widest * s.segments_per_turn / (2.0 * kPi) - 1e-9)));
  const double dphi = s.length / pp / nj;
  return make_lattice_solid(ni, nj, nk, [&](int i, int j, int k) {
    const double r = graded_radius(s, r0, s.outer_radius, i, ni);
    const double a = blade_axial_thickness(s, r);
    const double shift = (0.5 - static_cast<double>(k) / nk) * a / pp;
    const double phi = phase + (-0.5 * s.length) / pp + shift + j * dphi;
    const double z = -0.5 * s.length + s.length * j / nj;
    return Vec3(r * std::cos(phi), r * std::sin(phi), z);
  });
}

std::optional<TriangleMesh> make_core(const ScrewParams& s) {
  const double h = 0.5 * s.length;
  const bool cone = s.nose_cone_length > 0.0;
  if (!s.hub && !cone) return std::nullopt;
  // Facets no longer than a blade facet is wide, so that no triangle spans the whole screw
  // (long slivers defeat a DEM broad phase).
  const double step = (s.outer_radius - s.inner_radius) / s.radial_segments;
  std::vector<std::array<double, 2>> profile;
  if (s.hub) {
    profile = {{0.0, -h}};
    extend_profile(profile, {s.inner_radius, -h}, step);
    extend_profile(profile, {s.inner_radius, h}, step);
    if (cone && cone_radius(s) != s.inner_radius)
      extend_profile(profile, {cone_radius(s), h}, step);
  } else {
    profile = {{0.0, h}};
    extend_profile(profile, {cone_radius(s), h}, step);
  }
  extend_profile(profile, {0.0, cone ? h + s.nose_cone_length : h}, step);
  return make_revolved_solid(profile, s.segments_per_turn);
}

}  // namespace

ScrewParts make_screw_parts(const ScrewParams& s) {
  require_valid(s);
  ScrewParts parts;
  for (int k = 0; k < s.blades; ++k) parts.blades.push_back(make_blade_solid(s, k));
  parts.core = make_core(s);
  if (!s.right_handed) {
    for (auto& b : parts.blades) mirror_x(b);
    if (parts.core) mirror_x(*parts.core);
  }
  return parts;
}

TriangleMesh make_screw_mesh(const ScrewParams& s) {
  ScrewParts parts = make_screw_parts(s);
  TriangleMesh m;
  for (const auto& b : parts.blades) m.append(b);
  if (parts.core) m.append(*parts.core);
  return m;
}

TriangleMesh make_screw_blade_surface(const ScrewParams& s, int blade) {
  require_valid(s);
  if (blade < 0 || blade >= s.blades)
    throw Error(fmt::format("screw: no blade {} (blades = {})", blade, s.blades));
  const double pp = pitch_per_radian(s);
  const double phase = 2.0 * kPi * blade / s.blades;
  const int ni = s.radial_segments, nj = axial_segments(s);
  TriangleMesh m;
  for (int j = 0; j <= nj; ++j) {
    const double theta = -0.5 * s.length / pp + s.length / pp * j / nj;
    for (int i = 0; i <= ni; ++i) {
      const double r = graded_radius(s, s.inner_radius, s.outer_radius, i, ni);
      m.vertices.emplace_back(r * std::cos(theta + phase), r * std::sin(theta + phase), pp * theta);
    }
  }
  auto id = [&](int i, int j) { return static_cast<std::uint32_t>(j * (ni + 1) + i); };
  // d/dr x d/dtheta is the helicoid normal, so (i, j) -> (i+1, j) -> (i+1, j+1) winds along it.
  for (int j = 0; j < nj; ++j)
    for (int i = 0; i < ni; ++i) {
      m.triangles.push_back({id(i, j), id(i + 1, j), id(i + 1, j + 1)});
      m.triangles.push_back({id(i, j), id(i + 1, j + 1), id(i, j + 1)});
    }
  if (!s.right_handed) mirror_x(m);
  return m;
}

}  // namespace helica
