#include "geometry/screw.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>

#include "core/error.hpp"
#include "geometry/mesh_check.hpp"
#include "io/config.hpp"

namespace helica {
namespace {

ScrewParams p_screw(double pitch) {
  ScrewParams s;
  s.pitch = pitch;
  s.outer_radius = 0.025;
  s.inner_radius = 0.005;
  s.length = 0.10;
  s.blades = 2;
  return s;
}

ScrewParams hgsl1() {
  ScrewParams s;
  s.pitch = 0.075;
  s.outer_radius = 0.05;
  s.inner_radius = 0.0375;
  s.length = 0.14;
  s.blades = 2;
  s.nose_cone_length = 0.04;
  return s;
}

double angle_deg(const Vec3& a, const Vec3& b) {
  return std::acos(std::clamp(a.normalized().dot(b.normalized()), -1.0, 1.0)) * 180.0 / kPi;
}

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

TEST(Screw, HelixAnglesOfP4P6P8) {
  // SPEC section 3: 75.7, 69.1, 63.0 degrees for r_o = 2.5 cm and p = 4, 6, 8 cm.
  EXPECT_NEAR(helix_angle_deg(p_screw(0.04)), 75.7, 0.05);
  EXPECT_NEAR(helix_angle_deg(p_screw(0.06)), 69.1, 0.05);
  EXPECT_NEAR(helix_angle_deg(p_screw(0.08)), 63.0, 0.05);
}

TEST(Screw, HelicoidAreaClosedFormMatchesIntegral) {
  // Midpoint rule on the defining integral dtheta * int sqrt(p'^2 + r^2) dr.
  const double pitch = 0.04, r1 = 0.005, r2 = 0.025, dth = 5.0 * kPi;
  const double pp = pitch / (2 * kPi);
  const int n = 20000;
  double sum = 0;
  for (int i = 0; i < n; ++i) {
    const double r = r1 + (r2 - r1) * (i + 0.5) / n;
    sum += std::sqrt(pp * pp + r * r) * (r2 - r1) / n;
  }
  EXPECT_NEAR(helicoid_area(pitch, r1, r2, dth), dth * sum, 1e-9 * dth * sum);
  // Zero pitch: the helicoid becomes an annulus, pi (r2^2 - r1^2) per turn.
  EXPECT_NEAR(helicoid_area(1e-9, r1, r2, 2 * kPi), kPi * (r2 * r2 - r1 * r1), 1e-12);
}

TEST(Screw, MeshesAreClosedAndOutward) {
  std::vector<ScrewParams> cases = {p_screw(0.04), p_screw(0.06), p_screw(0.08), hgsl1()};
  ScrewParams left = p_screw(0.06);
  left.right_handed = false;
  cases.push_back(left);
  ScrewParams bare = p_screw(0.04);
  bare.hub = false;
  bare.blades = 1;
  cases.push_back(bare);
  ScrewParams cone_only = bare;
  cone_only.nose_cone_length = 0.03;
  cone_only.nose_cone_radius = 0.02;
  cases.push_back(cone_only);
  for (const auto& s : cases) {
    const ScrewParts parts = make_screw_parts(s);
    for (const auto& b : parts.blades)
      EXPECT_TRUE(check_mesh(b).closed_outward()) << check_mesh(b).describe();
    if (parts.core) {
      EXPECT_TRUE(check_mesh(*parts.core).closed_outward()) << check_mesh(*parts.core).describe();
    }
    const MeshCheck c = check_mesh(make_screw_mesh(s));
    EXPECT_TRUE(c.closed_outward()) << c.describe();
    EXPECT_EQ(c.degenerate_triangles, 0u);
    // No triangle spans the screw: hub and cone facets are cut to the blade facet width.
    EXPECT_LT(c.max_edge_length, 0.35 * s.length);
  }
}

TEST(Screw, BladesEndFlatAtHalfLengthAndStayInsideOuterRadius) {
  const ScrewParams s = p_screw(0.06);
  const BoundingBox b = bounding_box(make_screw_mesh(s));
  EXPECT_NEAR(b.min.z(), -0.05, 1e-12);
  EXPECT_NEAR(b.max.z(), 0.05, 1e-12);
  for (const auto& v : make_screw_mesh(s).vertices)
    EXPECT_LE(std::hypot(v.x(), v.y()), s.outer_radius + 1e-12);
}

// Largest angle between a facet normal of blade 0's mid-surface and SPEC's formula evaluated at
// the facet's centroid: the resolution figure quoted in docs/geometry.md.
double max_midsurface_normal_error_deg(const ScrewParams& s) {
  const TriangleMesh m = make_screw_blade_surface(s, 0);
  double worst = 0;
  for (std::size_t t = 0; t < m.size(); ++t) {
    const Vec3 c = m.centroid(t);
    const Vec3 n = helicoid_normal(s.pitch, std::hypot(c.x(), c.y()), std::atan2(c.y(), c.x()));
    worst = std::max(worst, angle_deg(m.normal(t), n));
  }
  return worst;
}

TEST(Screw, MidSurfaceFacetNormalsAreTheFormulaAtAVertex) {
  // The helicoid is ruled along r, and each facet has one exact radial edge (r_j..r_j+1 at
  // fixed theta). Its normal is then d_r x (chord) = the formula at the far end of that edge
  // with r scaled by sin(dtheta)/dtheta, so it must match the formula at one of its vertices
  // to within the angle that r-scaling makes: d(atan(r/p')) = (r p' / (p'^2 + r^2)) dtheta^2/6
  // <= dtheta^2 / 12 rad (0.0364 deg at 72 segments per turn).
  for (double pitch : {0.04, 0.06, 0.08}) {
    for (bool right : {true, false}) {
      ScrewParams s = p_screw(pitch);
      s.right_handed = right;
      const double bound = (2 * kPi / s.segments_per_turn) * (2 * kPi / s.segments_per_turn) / 12 *
                           180 / kPi * 1.0001;
      for (int blade = 0; blade < 2; ++blade) {
        const TriangleMesh m = make_screw_blade_surface(s, blade);
        double worst = 0;
        for (std::size_t t = 0; t < m.size(); ++t) {
          double best = 180;
          for (int c = 0; c < 3; ++c) {
            Vec3 v = m.vertex(t, c);
            if (!right) v.x() = -v.x();  // formula for the right-handed twin, then mirror back
            Vec3 n = helicoid_normal(pitch, std::hypot(v.x(), v.y()), std::atan2(v.y(), v.x()));
            if (!right) n.x() = -n.x();
            best = std::min(best, angle_deg(m.normal(t), n));
          }
          worst = std::max(worst, best);
        }
        EXPECT_LT(worst, bound) << "pitch " << pitch << " blade " << blade << " right " << right;
      }
    }
  }
}

TEST(Screw, MidSurfaceNormalErrorAtCentroidsShrinksWithResolution) {
  // At the centroid a facet is off by part of the normal's turn across it; graded radial
  // spacing keeps that turn equal on every radial segment. Measured at the defaults (4 radial,
  // 72 per turn): about 4.3 deg for P4/P6/P8; 4x finer in both directions must cut it 3x.
  for (double pitch : {0.04, 0.06, 0.08}) {
    ScrewParams s = p_screw(pitch);
    const double coarse = max_midsurface_normal_error_deg(s);
    EXPECT_LT(coarse, 5.0) << "pitch " << pitch;
    s.radial_segments = 16;
    s.segments_per_turn = 288;
    const double fine = max_midsurface_normal_error_deg(s);
    EXPECT_LT(fine, coarse / 3) << "pitch " << pitch;
  }
}

TEST(Screw, SolidBladeFacesCarryHelicoidNormals) {
  // Top faces of blade 0 (the last vertex layer) are the mid-surface displaced by half the
  // thickness; the point at cylindrical angle psi there belongs to the mid-surface parameter
  // theta = psi + t p' / (2 r sqrt(p'^2 + r^2)). Bottom faces (first layer) carry the opposite
  // normal. Tolerance: the mid-surface's own facet error at the same resolution (0.87 deg)
  // plus 0.5 deg for the sheared grid and the second-order offset (measured total 1.35 deg).
  ScrewParams s = p_screw(0.04);
  s.radial_segments = 16;
  s.segments_per_turn = 288;
  const TriangleMesh blade = make_screw_parts(s).blades[0];
  const double pp = s.pitch / (2 * kPi);
  const std::size_t layer =
      static_cast<std::size_t>(s.radial_segments + 1) *
      static_cast<std::size_t>(std::ceil(s.segments_per_turn * s.length / s.pitch) + 1);
  const std::size_t nv = blade.vertices.size();
  double worst = 0;
  std::size_t top = 0, bottom = 0;
  for (std::size_t t = 0; t < blade.size(); ++t) {
    const auto& tri = blade.triangles[t];
    const bool all_top = tri[0] >= nv - layer && tri[1] >= nv - layer && tri[2] >= nv - layer;
    const bool all_bottom = tri[0] < layer && tri[1] < layer && tri[2] < layer;
    if (!all_top && !all_bottom) continue;
    const Vec3 c = blade.centroid(t);
    const double r = std::hypot(c.x(), c.y());
    const double shift = s.blade_thickness * pp / (2 * r * std::sqrt(pp * pp + r * r));
    const double psi = std::atan2(c.y(), c.x());
    const Vec3 n = all_top ? helicoid_normal(s.pitch, r, psi + shift)
                           : Vec3(-helicoid_normal(s.pitch, r, psi - shift));
    worst = std::max(worst, angle_deg(blade.normal(t), n));
    ++(all_top ? top : bottom);
  }
  EXPECT_EQ(top, static_cast<std::size_t>(2 * s.radial_segments * 720));
  EXPECT_EQ(top, bottom);
  ScrewParams mid = s;
  const double facet_error = max_midsurface_normal_error_deg(mid);
  EXPECT_LT(worst, facet_error + 0.5);
}

TEST(Screw, BladeAreaAndVolumeAgreeWithFormulas) {
  for (double pitch : {0.04, 0.06, 0.08}) {
    ScrewParams s = p_screw(pitch);
    const double dth = s.length / (pitch / (2 * kPi));
    // Mid-surface: each facet pair spans dr x dtheta with the ruling lengths at r_j and r_j+1,
    // i.e. the trapezoid rule on int sqrt(p'^2 + r^2) dr (0.1-0.2 % high at 4 radial segments,
    // as sqrt is convex); refining converges on the closed form.
    const double a_exact = helicoid_area(pitch, s.inner_radius, s.outer_radius, dth);
    EXPECT_NEAR(make_screw_blade_surface(s, 0).total_area(), a_exact, 3e-3 * a_exact);
    ScrewParams fine = s;
    fine.radial_segments = 32;
    fine.segments_per_turn = 288;
    EXPECT_NEAR(make_screw_blade_surface(fine, 0).total_area(), a_exact, 2e-4 * a_exact);
    EXPECT_NEAR(screw_blade_area(s), 2 * a_exact, 1e-12);
    // Blade solid: volume = thickness x mid-surface area from its root radius (exact for the
    // axial-shift construction, up to faceting).
    const ScrewParts parts = make_screw_parts(s);
    const double v_blade =
        s.blade_thickness * helicoid_area(pitch, blade_root_radius(s), s.outer_radius, dth);
    for (const auto& b : parts.blades) EXPECT_NEAR(b.volume(), v_blade, 3e-3 * v_blade);
    // Hub: polygon of segments_per_turn sides inscribed in the circle.
    const int n = s.segments_per_turn;
    const double v_hub =
        0.5 * n * std::sin(2 * kPi / n) * s.inner_radius * s.inner_radius * s.length;
    EXPECT_NEAR(parts.core->volume(), v_hub, 1e-9 * v_hub);
    // Whole mesh = sum of parts; the union formula differs by the hidden blade roots only.
    const double v_mesh = make_screw_mesh(s).volume();
    EXPECT_NEAR(v_mesh, 2 * v_blade + v_hub, 3e-3 * v_mesh);
    const double hidden =
        2 * s.blade_thickness * helicoid_area(pitch, blade_root_radius(s), s.inner_radius, dth);
    EXPECT_NEAR(screw_solid_volume(s), v_mesh - hidden, 3e-3 * v_mesh);
  }
}

TEST(Screw, CrossSectionsAreRotationsOfEachOther) {
  // SPEC: a screw pontoon is radially continuous, no taper. Row j of the mid-surface (fixed z)
  // must be row 0 turned by z_j / p' about the axis.
  const ScrewParams s = p_screw(0.06);
  const TriangleMesh m = make_screw_blade_surface(s, 0);
  const int ni = s.radial_segments + 1;
  const double pp = s.pitch / (2 * kPi);
  const std::size_t rows = m.vertices.size() / ni;
  for (std::size_t j = 0; j < rows; ++j)
    for (int i = 0; i < ni; ++i) {
      const Vec3 a = m.vertices[i], b = m.vertices[j * ni + i];
      const double turn = (b.z() - a.z()) / pp;
      const Vec3 rotated(a.x() * std::cos(turn) - a.y() * std::sin(turn),
                         a.x() * std::sin(turn) + a.y() * std::cos(turn), b.z());
      EXPECT_LT((rotated - b).norm(), 1e-15) << j << " " << i;
    }
}

TEST(Screw, TwoBladesAreOneBladeTurnedHalfATurn) {
  ScrewParams n2 = p_screw(0.06);
  ScrewParams n1 = n2;
  n1.blades = 1;
  const ScrewParts p2 = make_screw_parts(n2), p1 = make_screw_parts(n1);
  ASSERT_EQ(p2.blades.size(), 2u);
  ASSERT_EQ(p1.blades.size(), 1u);
  ASSERT_EQ(p1.blades[0].vertices.size(), p2.blades[0].vertices.size());
  for (std::size_t v = 0; v < p2.blades[0].vertices.size(); ++v) {
    const Vec3 a = p2.blades[0].vertices[v];
    EXPECT_LT((p1.blades[0].vertices[v] - a).norm(), 1e-14);
    // Half a turn about z: (x, y, z) -> (-x, -y, z).
    EXPECT_LT((p2.blades[1].vertices[v] - Vec3(-a.x(), -a.y(), a.z())).norm(), 1e-12);
  }
  EXPECT_NEAR(make_screw_mesh(n2).volume() - make_screw_mesh(n1).volume(), p1.blades[0].volume(),
              1e-12);
}

TEST(Screw, LeftHandedIsTheMirrorImage) {
  ScrewParams right = p_screw(0.04);
  ScrewParams left = right;
  left.right_handed = false;
  const TriangleMesh r = make_screw_mesh(right), l = make_screw_mesh(left);
  ASSERT_EQ(r.vertices.size(), l.vertices.size());
  for (std::size_t v = 0; v < r.vertices.size(); ++v)
    EXPECT_LT(
        (l.vertices[v] - Vec3(-r.vertices[v].x(), r.vertices[v].y(), r.vertices[v].z())).norm(),
        1e-15);
  EXPECT_NEAR(l.volume(), r.volume(), 1e-12);
  // Along a right-handed blade the angle grows with z (counter-clockwise seen from +z);
  // along a left-handed one it shrinks.
  auto winding = [](const TriangleMesh& m) {
    const Vec3 a = m.vertices[2], b = m.vertices[2 + 5];  // same radius, consecutive z rows
    return (a.x() * b.y() - a.y() * b.x()) * (b.z() - a.z());
  };
  EXPECT_GT(winding(make_screw_blade_surface(right, 0)), 0);
  EXPECT_LT(winding(make_screw_blade_surface(left, 0)), 0);
}

TEST(Screw, NoseConeSitsOnThePlusZEnd) {
  ScrewParams s = hgsl1();
  const BoundingBox b = bounding_box(make_screw_mesh(s));
  EXPECT_NEAR(b.max.z(), s.length / 2 + s.nose_cone_length, 1e-12);
  EXPECT_NEAR(b.min.z(), -s.length / 2, 1e-12);
  const int n = s.segments_per_turn;
  const double polygon = 0.5 * n * std::sin(2 * kPi / n);
  const double r = s.inner_radius;
  const double v_core = polygon * r * r * (s.length + s.nose_cone_length / 3);
  EXPECT_NEAR(make_screw_parts(s).core->volume(), v_core, 1e-9 * v_core);
}

TEST(Screw, ThickBladeOnThinHubIsRejected) {
  ScrewParams s = p_screw(0.04);
  s.inner_radius = 0.0005;
  s.blade_thickness = 0.004;
  const std::string msg = error_of([&] { make_screw_mesh(s); });
  EXPECT_NE(msg.find("blade_thickness"), std::string::npos) << msg;
  EXPECT_NE(msg.find("axial gap"), std::string::npos) << msg;
}

TEST(Screw, CountsAreCheckedBeforeNarrowingAndAHugeScrewBeforeItsTriangles) {
  // 4294967298 would become 2 if cast to int before the check.
  auto blades = ConfigDocument::from_string(
      "[screw]\npitch = 0.04\nouter_radius = 0.025\nlength = 0.1\nblades = 4294967298\n", "b.toml");
  std::string msg = error_of([&] { read_screw(blades.root().require_table("screw")); });
  EXPECT_NE(msg.find("b.toml:5"), std::string::npos) << msg;
  EXPECT_NE(msg.find("must be in [1, 64], got 4294967298"), std::string::npos) << msg;
  auto long_screw = ConfigDocument::from_string(
      "[screw]\npitch = 0.04\nouter_radius = 0.025\nlength = 1000.0\n", "l.toml");
  msg = error_of([&] { read_screw(long_screw.root().require_table("screw")); });
  EXPECT_NE(msg.find("'length'"), std::string::npos) << msg;
  EXPECT_NE(msg.find("more than the 2e+07 a generated body may have"), std::string::npos) << msg;
  // The study's P4 (10 cm) stays far below the bound.
  EXPECT_FALSE(check_screw(p_screw(0.04)).has_value());
}

TEST(Screw, ReadsConfigWithDefaultsAndChecksKeys) {
  auto doc = ConfigDocument::from_string(
      "[screw]\npitch = 0.04\nouter_radius = 0.025\nlength = 0.1\nhandedness = 'left'\n", "s.toml");
  const ScrewParams s = read_screw(doc.root().require_table("screw"));
  EXPECT_DOUBLE_EQ(s.inner_radius, 0.005);  // default outer_radius / 5
  EXPECT_EQ(s.blades, 2);
  EXPECT_FALSE(s.right_handed);
  EXPECT_DOUBLE_EQ(s.blade_thickness, 0.002);

  auto typo = ConfigDocument::from_string(
      "[screw]\npitch = 0.04\nouter_radius = 0.025\nlength = 0.1\nblade = 1\n", "t.toml");
  std::string msg = error_of([&] { read_screw(typo.root().require_table("screw")); });
  EXPECT_NE(msg.find("t.toml:5"), std::string::npos) << msg;
  EXPECT_NE(msg.find("did you mean 'blades'"), std::string::npos) << msg;

  auto missing =
      ConfigDocument::from_string("[screw]\nouter_radius = 0.025\nlength = 0.1\n", "m.toml");
  msg = error_of([&] { read_screw(missing.root().require_table("screw")); });
  EXPECT_NE(msg.find("'pitch'"), std::string::npos) << msg;

  auto inner = ConfigDocument::from_string(
      "[screw]\npitch = 0.04\nouter_radius = 0.025\ninner_radius = 0.03\nlength = 0.1\n", "i.toml");
  msg = error_of([&] { read_screw(inner.root().require_table("screw")); });
  EXPECT_NE(msg.find("i.toml:4"), std::string::npos) << msg;
  EXPECT_NE(msg.find("inner_radius"), std::string::npos) << msg;

  auto hand = ConfigDocument::from_string(
      "[screw]\npitch = 0.04\nouter_radius = 0.025\nlength = 0.1\nhandedness = 'lefty'\n",
      "h.toml");
  msg = error_of([&] { read_screw(hand.root().require_table("screw")); });
  EXPECT_NE(msg.find("\"right\" or \"left\""), std::string::npos) << msg;

  auto cone = ConfigDocument::from_string(
      "[screw]\npitch = 0.04\nouter_radius = 0.025\nlength = 0.1\nnose_cone_radius = 0.01\n",
      "c.toml");
  msg = error_of([&] { read_screw(cone.root().require_table("screw")); });
  EXPECT_NE(msg.find("c.toml:5"), std::string::npos) << msg;
  EXPECT_NE(msg.find("nose_cone_length is 0"), std::string::npos) << msg;
}

}  // namespace
}  // namespace helica
