#include "geometry/wheel.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>

#include "core/error.hpp"
#include "geometry/mesh_check.hpp"
#include "io/config.hpp"

namespace helica {
namespace {

WheelParams gsl1(GrouserType g) {
  WheelParams w;
  w.diameter = 0.075;
  w.width = 0.14;
  w.grousers = g;
  w.grouser_height = g == GrouserType::none ? 0.0 : 0.0125;
  w.grouser_count = g == GrouserType::straight ? 14 : 4;
  w.bihelix_band_width = 0.02;
  return w;
}

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

double polygon_factor(int n) { return 0.5 * n * std::sin(2 * kPi / n) / kPi; }

TEST(Wheel, PlainCylinder) {
  const WheelParams w = gsl1(GrouserType::none);
  const TriangleMesh m = make_wheel_mesh(w);
  const MeshCheck c = check_mesh(m);
  EXPECT_TRUE(c.closed_outward()) << c.describe();
  const double R = w.radius();
  EXPECT_NEAR(m.volume(), polygon_factor(w.circumferential_segments) * kPi * R * R * w.width,
              1e-12);
  const BoundingBox b = bounding_box(m);
  EXPECT_NEAR(b.min.y(), -0.07, 1e-12);
  EXPECT_NEAR(b.max.y(), 0.07, 1e-12);
  EXPECT_NEAR(b.max.z(), R, 1e-12);  // a vertex sits at psi = 0, on +z
  // No long slivers: rim rows and disc rings at most 4 rim facets long (+ the facet diagonal).
  const double facet = 2 * kPi * R / w.circumferential_segments;
  EXPECT_EQ(wheel_width_segments(w), 15);  // ceil(14 cm / (4 x 2.454 mm))
  EXPECT_LT(c.max_edge_length, std::hypot(4 * facet, facet));
}

TEST(Wheel, StraightGrousersCountHeightThickness) {
  const WheelParams w = gsl1(GrouserType::straight);
  const WheelParts parts = make_wheel_parts(w);
  ASSERT_EQ(parts.grousers.size(), 14u);
  const double depth = grouser_root_depth(w);
  EXPECT_GT(depth, w.radius() * (1 - std::cos(kPi / w.circumferential_segments)));
  for (std::size_t g = 0; g < parts.grousers.size(); ++g) {
    const TriangleMesh& p = parts.grousers[g];
    EXPECT_TRUE(check_mesh(p).closed_outward());
    // A flat plate: thickness x (height + sunk root) x width, exactly.
    EXPECT_NEAR(p.volume(), w.grouser_thickness * (w.grouser_height + depth) * w.width, 1e-15);
    // Centred at psi = 2 pi g / 14; tip at R + h.
    Vec3 c = Vec3::Zero();
    double r_max = 0;
    for (const auto& v : p.vertices) {
      c += v / static_cast<double>(p.vertices.size());
      r_max = std::max(r_max, std::hypot(v.x(), v.z()));
    }
    EXPECT_NEAR(std::atan2(c.x(), c.z()), std::remainder(2 * kPi * g / 14, 2 * kPi), 1e-12);
    EXPECT_NEAR(r_max, std::hypot(w.radius() + w.grouser_height, 0.5 * w.grouser_thickness), 1e-12);
  }
  EXPECT_TRUE(check_mesh(make_wheel_mesh(w)).closed_outward());
}

TEST(Wheel, BihelixConstructionByHand) {
  // GSL1-B: R = 3.75 cm, width 14 cm, band 2 cm: each half spans 6 cm axially with centre-line
  // length 7 cm, so it wraps sqrt(0.07^2 - 0.06^2) / 0.0375 = 0.961481 rad at 31.00 deg from
  // the axle direction.
  const WheelParams w = gsl1(GrouserType::bihelix);
  EXPECT_NEAR(bihelix_wrap_rad(w), 0.961481, 1e-6);
  EXPECT_NEAR(bihelix_helix_angle_rad(w) * 180 / kPi, 31.00, 0.01);
  const WheelParts parts = make_wheel_parts(w);
  ASSERT_EQ(parts.grousers.size(), 8u);
  const double depth = grouser_root_depth(w);
  for (std::size_t g = 0; g < parts.grousers.size(); ++g) {
    const TriangleMesh& p = parts.grousers[g];
    EXPECT_TRUE(check_mesh(p).closed_outward()) << check_mesh(p).describe();
    // Same thickness and length as a straight grouser: one winding (two halves) holds the
    // volume of a straight plate, thickness x (height + root) x width (faceting: < 0.5 %).
    const double half = w.grouser_thickness * (w.grouser_height + depth) * 0.5 * w.width;
    EXPECT_NEAR(p.volume(), half, 5e-3 * half);
    // Flat ends at the band edge and the wheel edge.
    const BoundingBox b = bounding_box(p);
    const double sign = g % 2 == 0 ? -1 : 1;
    EXPECT_NEAR(std::min(std::abs(b.min.y()), std::abs(b.max.y())), 0.01, 1e-12);
    EXPECT_NEAR(std::max(std::abs(b.min.y()), std::abs(b.max.y())), 0.07, 1e-12);
    EXPECT_GT(sign * (b.min.y() + b.max.y()), 0);
  }
  // The two halves of a winding are mirror images in y.
  for (std::size_t v = 0; v < parts.grousers[0].vertices.size(); ++v) {
    const Vec3 a = parts.grousers[0].vertices[v], b = parts.grousers[1].vertices[v];
    EXPECT_LT((a - Vec3(b.x(), -b.y(), b.z())).norm(), 1e-15);
  }
  EXPECT_TRUE(check_mesh(make_wheel_mesh(w)).closed_outward());
}

TEST(Wheel, BihelixPushesGrainsOutwards) {
  // Spin +1 rad/s about +y: a surface point moves with v = e_y x p. The faces that lead the
  // motion (n . v > 0) are the ones that shove grains; on both halves their normals must point
  // away from the middle band (n_y has the sign of y). Straight plates push with n_y = 0.
  const WheelParams w = gsl1(GrouserType::bihelix);
  std::size_t leading = 0;
  for (const auto& g : make_wheel_parts(w).grousers) {
    for (std::size_t t = 0; t < g.size(); ++t) {
      const Vec3 c = g.centroid(t), n = g.normal(t);
      const Vec3 v = Vec3::UnitY().cross(c);
      if (n.dot(v.normalized()) < 0.1) continue;
      ++leading;
      EXPECT_GT(n.y() * c.y(), 0.0) << "face at " << c.transpose();
      // Magnitude: the face turns away from the tangent by the helix angle at its radius r,
      // atan(r wrap / 6 cm): 31.0 deg at the rim, 38.7 deg at the grouser tip.
      EXPECT_GT(std::abs(n.y()), std::sin(bihelix_helix_angle_rad(w)) - 0.01);
      EXPECT_LT(std::abs(n.y()),
                std::sin(std::atan((w.radius() + w.grouser_height) * bihelix_wrap_rad(w) / 0.06)) +
                    0.001);
    }
  }
  EXPECT_GT(leading, 8u * 10u);
  for (const auto& g : make_wheel_parts(gsl1(GrouserType::straight)).grousers)
    for (std::size_t t = 0; t < g.size(); ++t) {
      const Vec3 c = g.centroid(t), n = g.normal(t);
      if (n.dot(Vec3::UnitY().cross(c).normalized()) > 0.1) {
        EXPECT_NEAR(n.y(), 0.0, 1e-12);
      }
    }
}

TEST(Wheel, AWheelOfTensOfMillionsOfTrianglesIsRefusedBeforeItIsMade) {
  auto wide = ConfigDocument::from_string("[wheel]\ndiameter = 0.075\nwidth = 1000.0\n", "w.toml");
  const std::string msg = error_of([&] { read_wheel(wide.root().require_table("wheel")); });
  EXPECT_NE(msg.find("'width'"), std::string::npos) << msg;
  EXPECT_NE(msg.find("a generated body may have"), std::string::npos) << msg;
  auto count = ConfigDocument::from_string(
      "[wheel]\ndiameter = 0.075\nwidth = 0.14\ncircumferential_segments = 4294967304\n", "c.toml");
  EXPECT_NE(error_of([&] { read_wheel(count.root().require_table("wheel")); }).find("must be in [8, 100000]"),
            std::string::npos);
}

TEST(Wheel, ReadsConfigAndRejectsBadKeys) {
  auto doc = ConfigDocument::from_string(
      "[wheel]\ndiameter = 0.075\nwidth = 0.14\ngrousers = 'bihelix'\ngrouser_height = 0.0125\n",
      "w.toml");
  const WheelParams w = read_wheel(doc.root().require_table("wheel"));
  EXPECT_EQ(w.grousers, GrouserType::bihelix);
  EXPECT_EQ(w.grouser_count, 4);
  EXPECT_DOUBLE_EQ(w.bihelix_band_width, 0.02);
  EXPECT_DOUBLE_EQ(w.grouser_thickness, 0.002);

  auto straight = ConfigDocument::from_string(
      "[wheel]\ndiameter = 0.075\nwidth = 0.14\ngrousers = 'straight'\ngrouser_height = 0.0125\n",
      "s.toml");
  EXPECT_EQ(read_wheel(straight.root().require_table("wheel")).grouser_count, 14);

  auto plain_with_h = ConfigDocument::from_string(
      "[wheel]\ndiameter = 0.075\nwidth = 0.14\ngrouser_height = 0.0125\n", "p.toml");
  std::string msg = error_of([&] { read_wheel(plain_with_h.root().require_table("wheel")); });
  EXPECT_NE(msg.find("p.toml:4"), std::string::npos) << msg;
  EXPECT_NE(msg.find("not used with grousers = \"none\""), std::string::npos) << msg;

  auto no_h = ConfigDocument::from_string(
      "[wheel]\ndiameter = 0.075\nwidth = 0.14\ngrousers = 'straight'\n", "n.toml");
  msg = error_of([&] { read_wheel(no_h.root().require_table("wheel")); });
  EXPECT_NE(msg.find("'grouser_height'"), std::string::npos) << msg;

  auto kind = ConfigDocument::from_string(
      "[wheel]\ndiameter = 0.075\nwidth = 0.14\ngrousers = 'spiral'\n", "k.toml");
  msg = error_of([&] { read_wheel(kind.root().require_table("wheel")); });
  EXPECT_NE(msg.find("\"bihelix\""), std::string::npos) << msg;

  auto crowded = ConfigDocument::from_string(
      "[wheel]\ndiameter = 0.075\nwidth = 0.14\ngrousers = 'straight'\ngrouser_height = 0.01\n"
      "grouser_count = 60\ngrouser_thickness = 0.003\n",
      "c.toml");
  msg = error_of([&] { read_wheel(crowded.root().require_table("wheel")); });
  EXPECT_NE(msg.find("grouser_count"), std::string::npos) << msg;

  auto short_blade = ConfigDocument::from_string(
      "[wheel]\ndiameter = 0.075\nwidth = 0.14\ngrousers = 'bihelix'\ngrouser_height = 0.01\n"
      "bihelix_blade_length = 0.1\n",
      "b.toml");
  msg = error_of([&] { read_wheel(short_blade.root().require_table("wheel")); });
  EXPECT_NE(msg.find("shorter than the axial span"), std::string::npos) << msg;
}

}  // namespace
}  // namespace helica
