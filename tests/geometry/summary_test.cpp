#include "geometry/summary.hpp"

#include <gtest/gtest.h>

#include "core/error.hpp"
#include "io/config.hpp"

namespace helica {
namespace {

BodyShape from(const std::string& toml) {
  const ConfigDocument doc = ConfigDocument::from_string(toml, "s.toml");
  return read_body_shape(doc.root());
}

TEST(Summary, ScrewFigures) {
  const BodyShape b =
      from("[screw]\nname = 'P4'\npitch = 0.04\nouter_radius = 0.025\nlength = 0.1\n");
  const ShapeSummary s = summarize_shape(b);
  EXPECT_EQ(s.json["kind"], "screw");
  EXPECT_TRUE(s.json["watertight"].get<bool>());
  EXPECT_NEAR(s.json["screw"]["helix_angle_deg"].get<double>(), 75.7, 0.05);
  EXPECT_EQ(s.json["triangles"].get<std::size_t>(), b.mesh.size());
  EXPECT_NEAR(s.json["bbox_size_m"][2].get<double>(), 0.1, 1e-12);
  EXPECT_THROW(summarize_shape(b, 0.2, 0.02), Error);
}

TEST(Summary, WheelSpacingCondition) {
  const BodyShape b = from(
      "[wheel]\ndiameter = 0.075\nwidth = 0.14\ngrousers = 'straight'\ngrouser_count = "
      "14\ngrouser_height = 0.0125\n");
  const ShapeSummary s = summarize_shape(b, 0.2, 0.02);
  EXPECT_EQ(s.json["wheel"]["grouser_count"].get<int>(), 14);
  EXPECT_EQ(s.json["wheel"]["min_grouser_count"].get<int>(), 14);
  EXPECT_NEAR(s.json["wheel"]["max_spacing_deg"].get<double>(), 0.4557079 * 180 / kPi, 1e-4);
  EXPECT_NEAR(s.json["bbox_size_m"][1].get<double>(), 0.14, 1e-12);
  EXPECT_THROW(summarize_shape(b, 0.2, std::nullopt), Error);
  const BodyShape plain = from("[wheel]\ndiameter = 0.075\nwidth = 0.14\n");
  EXPECT_THROW(summarize_shape(plain, 0.2, 0.02), Error);
}

}  // namespace
}  // namespace helica
