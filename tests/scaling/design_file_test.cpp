// Design configs: reading, writing the companion config, and reading it back.
#include <gtest/gtest.h>

#include <cmath>
#include <toml++/toml.h>

#include "core/error.hpp"
#include "io/config.hpp"
#include "scaling/check.hpp"
#include "scaling/design_file.hpp"
#include "scaling/vehicle.hpp"

namespace helica::scaling {
namespace {

const std::string kExamples = std::string(HELICA_SOURCE_DIR) + "/examples/scaling/";

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

TEST(DesignFile, ReadsTheScrewExample) {
  const DesignSource s = read_design_config(kExamples + "hgsl1.toml");
  const Design& d = s.design;
  EXPECT_EQ(d.kind, VehicleKind::screw);
  EXPECT_EQ(d.name, "HGSL-1");
  EXPECT_DOUBLE_EQ(d.gravity, 9.81);
  EXPECT_DOUBLE_EQ(*d.mass, 1.441);
  ASSERT_EQ(d.omega.size(), 5u);
  EXPECT_NEAR(d.omega[0], 15.0 * 2.0 * M_PI / 60.0, 1e-12);
  EXPECT_DOUBLE_EQ(*length_of(d, "pitch"), 0.075);
  EXPECT_DOUBLE_EQ(*length_of(d, "inner_radius"), 0.0375);
  EXPECT_DOUBLE_EQ(*length_of(d, "nose_cone_length"), 0.04);
  EXPECT_DOUBLE_EQ(*d.span, 0.14);
  EXPECT_DOUBLE_EQ(*d.bulk_density, 1561.0);
  EXPECT_TRUE(plausibility_warnings(d).empty());
}

TEST(DesignFile, Hgsl2CompanionConfigRoundTrips) {
  const DesignSource base = read_design_config(kExamples + "hgsl1.toml");
  const Scalars sc{1.2, 1.44, 1.0};
  const Design comp = scale_design(base.design, sc, "HGSL-2");
  const std::string text = companion_config(base, comp, sc, {"companion of HGSL-1"});
  EXPECT_EQ(text.rfind("# companion of HGSL-1\n", 0), 0u);
  const DesignSource back = parse_design_config(text, "hgsl2.toml");
  EXPECT_EQ(back.design.name, "HGSL-2");
  EXPECT_NEAR(back.screw->pitch, 0.09, 1e-12);
  EXPECT_NEAR(back.screw->outer_radius, 0.06, 1e-12);
  EXPECT_NEAR(back.screw->inner_radius, 0.045, 1e-12);
  EXPECT_NEAR(back.screw->length, 0.14, 1e-12);
  EXPECT_NEAR(back.screw->nose_cone_length, 0.048, 1e-12);
  EXPECT_NEAR(back.screw->blade_thickness, 0.0024, 1e-12);  // default 2 mm, scaled too
  EXPECT_NEAR(*back.design.mass, 1.441 * 1.44, 1e-12);
  EXPECT_NEAR(rad_s_to_rpm(back.design.omega[2]), 45.0 / std::sqrt(1.2), 1e-9);
  EXPECT_DOUBLE_EQ(*back.design.bulk_density, 1561.0);  // [scaling] copied
  const CheckResult r = check_pair(base.design, back.design, 1e-9);
  EXPECT_TRUE(r.valid);
  EXPECT_NEAR(r.scalars.size, 1.2, 1e-12);
  EXPECT_NEAR(r.scalars.mass, 1.44, 1e-12);
}

TEST(DesignFile, LunarCompanionKeepsOtherSectionsUnchanged) {
  const DesignSource base = read_design_config(kExamples + "p6_craft.toml");
  const Scalars sc{1.0, 1.0, 1.62 / 9.81};
  const Design comp = scale_design(base.design, sc, "P6-moon");
  const std::string text = companion_config(base, comp, sc, {});
  const toml::table t = toml::parse(text);
  EXPECT_EQ(t["environment"]["gravity"].value_or(std::string()), "moon");
  EXPECT_EQ(t["medium"]["material"].value_or(std::string()), "glass_beads");
  EXPECT_DOUBLE_EQ(t["medium"]["aspect_ratio"].value_or(0.0), 1.1);
  EXPECT_DOUBLE_EQ(t["bed"]["fill_height"].value_or(0.0), 0.10);
  EXPECT_DOUBLE_EQ(t["simulation"]["duration"].value_or(0.0), 3.0);
  EXPECT_NEAR(t["vehicle"]["rpm"][0].value_or(0.0), 30.0 * std::sqrt(1.62 / 9.81), 1e-9);  // 12.19
  EXPECT_NEAR(t["vehicle"]["rpm"][2].value_or(0.0), 45.72, 0.005);
  EXPECT_DOUBLE_EQ(t["screw"]["pitch"].value_or(0.0), 0.06);
}

TEST(DesignFile, OtherSectionsAreCopiedAsWritten) {
  const std::string text =
      "# base comment\n[vehicle]\nmass = 2.0\nrpm = [30]\n[screw]\npitch = 0.06\nouter_radius = 0.025\n"
      "length = 0.1\n[medium]\nmaterial = \"glass_beads\"   # kept comment\ndiameter = 0.002\n"
      "[study]\nnotes = \"\"\"\n[vehicle]\nnot a header\n\"\"\"\n";
  const DesignSource base = parse_design_config(text, "b.toml");
  const Scalars sc{2.0, 8.0, 1.0};
  const std::string out = companion_config(base, scale_design(base.design, sc, "big"), sc, {"hdr"});
  const toml::table t = toml::parse(out);
  // The multi-line string fools the line-based copy; the check notices and toml++ writes it all.
  EXPECT_EQ(t["study"]["notes"].value_or(std::string()), "[vehicle]\nnot a header\n");
  EXPECT_EQ(t["medium"]["material"].value_or(std::string()), "glass_beads");
  EXPECT_DOUBLE_EQ(t["screw"]["pitch"].value_or(0.0), 0.12);
  EXPECT_DOUBLE_EQ(t["vehicle"]["mass"].value_or(0.0), 16.0);
  // Without the trap the copy is verbatim, comments included, and numbers are short.
  const std::string plain = text.substr(0, text.find("[study]"));
  const DesignSource b2 = parse_design_config(plain, "b.toml");
  const std::string out2 = companion_config(b2, scale_design(b2.design, {1.2, 1.44, 1.0}, "c"), {1.2, 1.44, 1.0}, {});
  EXPECT_NE(out2.find("material = \"glass_beads\"   # kept comment\n"), std::string::npos) << out2;
  EXPECT_NE(out2.find("pitch = 0.072\n"), std::string::npos) << out2;
  EXPECT_EQ(out2.find("# base comment"), std::string::npos);
}

TEST(DesignFile, BihelixWheelCompanionKeepsItsShape) {
  const std::string text = R"(
[vehicle]
mass = 1.477
rpm = [15, 30]
[wheel]
name = "GSL1-B"
diameter = 0.075
width = 0.14
grousers = "bihelix"
grouser_height = 0.0125
bihelix_band_width = 0.02
bihelix_blade_length = 0.16
)";
  const DesignSource base = parse_design_config(text, "gsl1b.toml");
  const Scalars sc{4.0 / 3.0, 1.778, 1.0};
  const Design comp = scale_design(base.design, sc, "GSL2-B");
  const DesignSource back = parse_design_config(companion_config(base, comp, sc, {}), "gsl2b.toml");
  EXPECT_NEAR(back.wheel->diameter, 0.1, 1e-12);
  EXPECT_NEAR(back.wheel->width, 0.14 * 1.778 * 9.0 / 16.0, 1e-12);
  EXPECT_NEAR(back.wheel->grouser_height, 0.0125 * 4.0 / 3.0, 1e-12);
  EXPECT_EQ(back.wheel->grouser_count, 4);
  EXPECT_NEAR(bihelix_wrap_rad(*back.wheel), bihelix_wrap_rad(*base.wheel), 1e-12);
  EXPECT_NEAR(back.wheel->bihelix_band_width / back.wheel->width, 0.02 / 0.14, 1e-12);
  const CheckResult r = check_pair(base.design, back.design, 1e-9);
  EXPECT_TRUE(r.valid) << (r.problems.empty() ? "" : r.problems[0]);
  // A straight-grouser wheel is not a companion of a bihelix one.
  std::string straight = text;
  straight.replace(straight.find("\"bihelix\""), 9, "\"straight\"");
  const std::string extra = "bihelix_band_width = 0.02\nbihelix_blade_length = 0.16\n";
  straight.replace(straight.find(extra), extra.size(), "");
  const CheckResult s = check_pair(base.design, parse_design_config(straight, "g.toml").design);
  EXPECT_FALSE(s.valid);
}

TEST(DesignFile, TableDesignsGiveAMinimalConfig) {
  const auto refs = read_design_ref(std::string(HELICA_SPEC_DATA) + "/screws.csv:HGSL-1");
  ASSERT_EQ(refs.size(), 1u);
  const Scalars sc{1.2, 1.44, 1.0};
  const Design comp = scale_design(refs[0].design, sc, "HGSL-2");
  const DesignSource back = parse_design_config(companion_config(refs[0], comp, sc, {}), "c.toml");
  EXPECT_NEAR(back.screw->pitch, 0.09, 1e-12);
  EXPECT_NEAR(back.screw->inner_radius, 0.045, 1e-12);
  const auto wheels = read_design_ref(std::string(HELICA_SPEC_DATA) + "/wheels.csv:GSL1G");
  ASSERT_EQ(wheels.size(), 3u);
  const Design wc = scale_design(wheels[0].design, {4.0 / 3.0, 2.59 / 1.46, 1.0}, "GSL2G");
  EXPECT_NE(error_of([&] { companion_config(wheels[0], wc, {}, {}); }).find("--grousers"), std::string::npos);
  const DesignSource wb = parse_design_config(companion_config(wheels[0], wc, {}, {}, "straight"), "w.toml");
  EXPECT_NEAR(wb.wheel->diameter, 0.1, 1e-12);
  EXPECT_NE(error_of([] { read_design_ref(std::string(HELICA_SPEC_DATA) + "/wheels.csv"); }).find(":NAME"),
            std::string::npos);
}

TEST(DesignFile, BadConfigsNameFileAndKey) {
  const std::string body = "[screw]\npitch = 0.06\nouter_radius = 0.025\nlength = 0.1\n";
  const std::string no_vehicle = error_of([&] { parse_design_config(body, "a.toml"); });
  EXPECT_NE(no_vehicle.find("vehicle"), std::string::npos) << no_vehicle;
  EXPECT_NE(error_of([&] { parse_design_config(body + "[vehicle]\nmas = 2.0\n", "a.toml"); }).find("mass"),
            std::string::npos);
  EXPECT_NE(error_of([&] { parse_design_config(body + "[vehicle]\nmass = 2.0\nmas = 2\n", "a.toml"); })
                .find("did you mean 'mass'"),
            std::string::npos);
  EXPECT_NE(error_of([&] { parse_design_config(body + "[vehicle]\nmass = -2.0\n", "a.toml"); }).find("must be > 0"),
            std::string::npos);
  const std::string zero_rpm = error_of([&] { parse_design_config(body + "[vehicle]\nmass = 2.0\nrpm = [30, 0]\n", "a.toml"); });
  EXPECT_NE(zero_rpm.find("a.toml:7"), std::string::npos) << zero_rpm;
  EXPECT_NE(zero_rpm.find("'rpm'"), std::string::npos) << zero_rpm;
  EXPECT_NE(error_of([&] { parse_design_config("[vehicle]\nmass = 2.0\n", "a.toml"); }).find("[screw] or a [wheel]"),
            std::string::npos);
  EXPECT_NE(error_of([&] { parse_design_config(body + "[vehicle]\nmass = 2.0\n[scaling]\nbulk_densty = 1500\n", "a.toml"); })
                .find("did you mean 'bulk_density'"),
            std::string::npos);
  EXPECT_NE(error_of([&] { parse_design_config(body + "[vehicle]\nmass = 2.0\n[screws]\n", "a.toml"); }).find("screws"),
            std::string::npos);
  EXPECT_NE(error_of([&] { parse_design_config("[screw]\npitch = -0.06\nouter_radius = 0.025\nlength = 0.1\n[vehicle]\nmass = 2\n", "a.toml"); })
                .find("a.toml:2"),
            std::string::npos);
  // A mass in grams reads fine but is flagged.
  const DesignSource g = parse_design_config(body + "[vehicle]\nmass = 2000.0\nrpm = [30]\n", "g.toml");
  EXPECT_FALSE(plausibility_warnings(g.design).empty());
}

TEST(Vehicle, ReadsMassAndSpeeds) {
  auto doc = ConfigDocument::from_string("[vehicle]\nmass = 2.5\nomega_rad_s = [1.0, 2.0]\nname = 'craft'\n", "v.toml");
  const VehicleSpec v = read_scaling_vehicle(doc.root().require_table("vehicle"));
  EXPECT_DOUBLE_EQ(v.mass, 2.5);
  EXPECT_EQ(v.omega, (std::vector<double>{1.0, 2.0}));
  EXPECT_EQ(v.name, "craft");
  auto both = ConfigDocument::from_string("[vehicle]\nmass = 2.5\nrpm = [1]\nomega_rad_s = [1.0]\n", "v.toml");
  EXPECT_NE(error_of([&] { read_scaling_vehicle(both.root().require_table("vehicle")); }).find("not both"), std::string::npos);
}

TEST(DesignFile, GravityLabels) {
  EXPECT_EQ(gravity_label(1.62), "moon");
  EXPECT_EQ(gravity_label(9.81), "earth");
  EXPECT_EQ(gravity_label(2.5), "2.5");
}

}  // namespace
}  // namespace helica::scaling
