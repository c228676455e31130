#include "geometry/body.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <functional>
#include <map>

#include "core/error.hpp"
#include "geometry/mesh_check.hpp"
#include "io/config.hpp"

namespace helica {
namespace {

namespace fs = std::filesystem;

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

TEST(Body, EveryExampleConfigGivesAClosedMesh) {
  // Expected kind, spin axis and triangle-count sanity for every examples/geometry config.
  const fs::path dir = fs::path(HELICA_SOURCE_DIR) / "examples" / "geometry";
  std::map<std::string, std::string> kinds = {
      {"p4.toml", "screw"},     {"p6.toml", "screw"},      {"p8.toml", "screw"},
      {"p4_n1.toml", "screw"},  {"hgsl1.toml", "screw"},   {"gsl1_g.toml", "wheel"},
      {"gsl1_b.toml", "wheel"}, {"gsl1_sp.toml", "wheel"}, {"cad_cube.toml", "mesh"}};
  std::size_t seen = 0;
  for (const auto& entry : fs::directory_iterator(dir)) {
    if (entry.path().extension() != ".toml") continue;
    const std::string name = entry.path().filename().string();
    ASSERT_TRUE(kinds.count(name)) << "example without a test expectation: " << name;
    ++seen;
    const ConfigDocument doc = ConfigDocument::from_file(entry.path().string());
    const BodyShape body = read_body_shape(doc.root());
    EXPECT_EQ(body_kind_name(body.kind), kinds[name]) << name;
    const MeshCheck c = check_mesh(body.mesh);
    EXPECT_TRUE(c.closed_outward()) << name << ": " << c.describe();
    EXPECT_NEAR(body.spin_axis.norm(), 1.0, 1e-15);
    if (body.kind == BodyKind::screw) {
      EXPECT_EQ(body.spin_axis, Vec3::UnitZ());
      ASSERT_TRUE(body.screw);
      EXPECT_GT(c.triangles, 1000u) << name;
    } else if (body.kind == BodyKind::wheel) {
      EXPECT_EQ(body.spin_axis, Vec3::UnitY());
      ASSERT_TRUE(body.wheel);
    }
  }
  EXPECT_EQ(seen, kinds.size());
}

TEST(Body, ScrewExamplesMatchTheDataTable) {
  // data/screws.csv: P4/P6/P8 pitch 4/6/8 cm, r_o 2.5 cm, 10 cm, 2 blades; HGSL-1 7.5/5/3.75/14 cm.
  const fs::path dir = fs::path(HELICA_SOURCE_DIR) / "examples" / "geometry";
  struct Row {
    const char* file;
    double pitch, ro, ri, len;
    int blades;
  };
  for (const Row& r :
       {Row{"p4.toml", 0.04, 0.025, 0.005, 0.10, 2}, Row{"p6.toml", 0.06, 0.025, 0.005, 0.10, 2},
        Row{"p8.toml", 0.08, 0.025, 0.005, 0.10, 2},
        Row{"hgsl1.toml", 0.075, 0.05, 0.0375, 0.14, 2}}) {
    const ConfigDocument doc = ConfigDocument::from_file((dir / r.file).string());
    const ScrewParams s = *read_body_shape(doc.root()).screw;
    EXPECT_DOUBLE_EQ(s.pitch, r.pitch) << r.file;
    EXPECT_DOUBLE_EQ(s.outer_radius, r.ro) << r.file;
    EXPECT_DOUBLE_EQ(s.inner_radius, r.ri) << r.file;
    EXPECT_DOUBLE_EQ(s.length, r.len) << r.file;
    EXPECT_EQ(s.blades, r.blades) << r.file;
  }
}

TEST(Body, MeshExampleIsScaledAndCentred) {
  const fs::path file = fs::path(HELICA_SOURCE_DIR) / "examples" / "geometry" / "cad_cube.toml";
  const ConfigDocument doc = ConfigDocument::from_file(file.string());
  const BodyShape body = read_body_shape(doc.root());
  EXPECT_NEAR(body.mesh.volume(), 8e-6, 1e-18);  // (2 cm)^3
  const BoundingBox b = bounding_box(body.mesh);
  EXPECT_LT((b.min - Vec3::Constant(-0.01)).norm(), 1e-15);
  EXPECT_LT((b.max - Vec3::Constant(0.01)).norm(), 1e-15);
  EXPECT_DOUBLE_EQ(body.mesh_scale, 0.001);
}

TEST(Body, ExactlyOneShape) {
  auto none = ConfigDocument::from_string("[environment]\ngravity = 'moon'\n", "none.toml");
  std::string msg = error_of([&] { read_body_shape(none.root()); });
  EXPECT_NE(msg.find("none.toml"), std::string::npos) << msg;
  EXPECT_NE(msg.find("[screw], [wheel] or [mesh]"), std::string::npos) << msg;

  auto two = ConfigDocument::from_string(
      "[screw]\npitch = 0.04\nouter_radius = 0.025\nlength = 0.1\n[wheel]\ndiameter = 0.075\nwidth "
      "= 0.14\n",
      "two.toml");
  msg = error_of([&] { read_body_shape(two.root()); });
  EXPECT_NE(msg.find("two.toml:5"), std::string::npos) << msg;
  EXPECT_NE(msg.find("found [screw] and [wheel]"), std::string::npos) << msg;
}

TEST(Body, MeshErrorsNameTheConfigKey) {
  // The STL path resolves against the folder of the config that names it.
  auto missing = ConfigDocument::from_string("[mesh]\nfile = 'nope.stl'\n", "/tmp/helica-none/m.toml");
  std::string msg = error_of([&] { read_body_shape(missing.root()); });
  EXPECT_NE(msg.find("m.toml:2"), std::string::npos) << msg;
  EXPECT_NE(msg.find("/tmp/helica-none/nope.stl: cannot open (expected an STL file): no such file"), std::string::npos) << msg;

  auto axis =
      ConfigDocument::from_string("[mesh]\nfile = 'x.stl'\nspin_axis = [0, 0, 0]\n", "a.toml");
  msg = error_of([&] { read_body_shape(axis.root()); });
  EXPECT_NE(msg.find("'spin_axis'"), std::string::npos) << msg;

  auto typo = ConfigDocument::from_string("[mesh]\nfile = 'x.stl'\nscal = 0.001\n", "t.toml");
  msg = error_of([&] { read_body_shape(typo.root()); });
  EXPECT_NE(msg.find("did you mean 'scale'"), std::string::npos) << msg;
}

}  // namespace
}  // namespace helica
