#include "geometry/stl.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>

#include "core/error.hpp"
#include "geometry/mesh_check.hpp"
#include "geometry/screw.hpp"
#include "geometry/wheel.hpp"

namespace helica {
namespace {

namespace fs = std::filesystem;

std::string tmp_path(const std::string& name) {
  const fs::path dir = fs::path(HELICA_BINARY_DIR) / "test_tmp" / "geometry";
  fs::create_directories(dir);
  return (dir / name).string();
}

void write_bytes(const std::string& path, const std::string& bytes) {
  std::ofstream(path, std::ios::binary) << bytes;
}

std::string read_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

TriangleMesh tetrahedron() {
  TriangleMesh m;
  m.vertices = {Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(0, 0, 1)};
  m.triangles = {{0, 2, 1}, {0, 1, 3}, {0, 3, 2}, {1, 2, 3}};
  return m;
}

TriangleMesh p4() {
  ScrewParams s;
  s.pitch = 0.04;
  s.outer_radius = 0.025;
  s.inner_radius = 0.005;
  s.length = 0.1;
  return make_screw_mesh(s);
}

TEST(Stl, BinaryRoundTripKeepsTopologyAndFloatPrecision) {
  const TriangleMesh m = p4();
  const std::string path = tmp_path("p4.stl");
  write_stl(path, m, true);
  EXPECT_EQ(fs::file_size(path), 84 + 50 * m.size());
  const TriangleMesh r = read_stl(path);
  ASSERT_EQ(r.size(), m.size());
  EXPECT_EQ(r.vertices.size(), m.vertices.size());  // welding restores the shared vertices
  EXPECT_TRUE(check_mesh(r).closed_outward()) << check_mesh(r).describe();
  for (std::size_t t = 0; t < m.size(); ++t)
    for (int c = 0; c < 3; ++c) {
      const Vec3 a = m.vertex(t, c), b = r.vertex(t, c);
      for (int d = 0; d < 3; ++d) EXPECT_EQ(b[d], static_cast<double>(static_cast<float>(a[d])));
    }
  EXPECT_NEAR(r.volume(), m.volume(), 1e-6 * m.volume());
}

TEST(Stl, AsciiRoundTripIsExact) {
  WheelParams w;
  w.diameter = 0.075;
  w.width = 0.14;
  w.grousers = GrouserType::bihelix;
  w.grouser_count = 4;
  w.grouser_height = 0.0125;
  w.bihelix_band_width = 0.02;
  const TriangleMesh m = make_wheel_mesh(w);
  const std::string path = tmp_path("gsl1b.stl");
  write_stl(path, m, false);
  EXPECT_EQ(read_bytes(path).rfind("solid helica", 0), 0u);
  const TriangleMesh r = read_stl(path);
  ASSERT_EQ(r.size(), m.size());
  EXPECT_EQ(r.vertices.size(), m.vertices.size());
  for (std::size_t t = 0; t < m.size(); ++t)
    for (int c = 0; c < 3; ++c) EXPECT_EQ(r.vertex(t, c), m.vertex(t, c));
  EXPECT_TRUE(check_mesh(r).closed_outward());
}

TEST(Stl, ScaleConvertsMillimetres) {
  TriangleMesh mm = tetrahedron();
  for (auto& v : mm.vertices) v *= 10.0;  // 10 mm edges
  const std::string path = tmp_path("tet_mm.stl");
  write_stl(path, mm, false);
  const TriangleMesh m = read_stl(path, 0.001);
  EXPECT_NEAR(m.volume(), 1e-6 / 6.0, 1e-18);
  EXPECT_NE(error_of([&] { read_stl(path, 0.0); }).find("scale"), std::string::npos);
}

TEST(Stl, BinaryWhoseHeaderStartsWithSolidIsStillBinary) {
  const std::string path = tmp_path("solid_header.stl");
  write_stl(path, tetrahedron(), true);
  std::string bytes = read_bytes(path);
  bytes.replace(0, 5, "solid");
  write_bytes(path, bytes);
  EXPECT_EQ(read_stl(path).size(), 4u);
}

TEST(Stl, AcceptsHandWrittenAscii) {
  const std::string path = tmp_path("hand.stl");
  write_bytes(path,
              "solid my part\n"
              "facet normal 0 0 0\n outer loop\n  vertex 0 0 0\n  vertex 0 1 0\n  vertex 1 0 0\n "
              "endloop\nendfacet\n"
              "facet normal 0 0 0\n outer loop\n  vertex 0 0 0\n  vertex 1 0 0\n  vertex 0 0 1\n "
              "endloop\nendfacet\n"
              "facet normal 0 0 0\n outer loop\n  vertex 0 0 0\n  vertex 0 0 1\n  vertex 0 1 0\n "
              "endloop\nendfacet\n"
              "facet normal 0 0 0\n outer loop\n  vertex 1 0 0\n  vertex 0 1 0\n  vertex 0 0 1\n "
              "endloop\nendfacet\n"
              "endsolid my part\n");
  const TriangleMesh m = read_stl(path);
  EXPECT_EQ(m.vertices.size(), 4u);
  EXPECT_TRUE(check_mesh(m).closed_outward());
  EXPECT_NEAR(m.volume(), 1.0 / 6.0, 1e-15);
  // Upper-case keywords and CRLF line ends, as some exporters write them.
  write_bytes(path,
              "SOLID X\r\nFACET NORMAL 0 0 -1\r\nOUTER LOOP\r\nVERTEX 0 0 0\r\nVERTEX 0 1 0\r\n"
              "VERTEX 1 0 0\r\nENDLOOP\r\nENDFACET\r\nENDSOLID X\r\n");
  EXPECT_EQ(read_stl(path).size(), 1u);
}

TEST(Stl, RejectsBadFiles) {
  std::string msg = error_of([] { read_stl("/nonexistent/part.stl"); });
  EXPECT_NE(msg.find("/nonexistent/part.stl: cannot open"), std::string::npos) << msg;

  // Truncated binary: the size field says 4 triangles, the file is 10 bytes short.
  const std::string good = tmp_path("tet.stl");
  write_stl(good, tetrahedron(), true);
  const std::string bytes = read_bytes(good);
  const std::string cut = tmp_path("truncated.stl");
  write_bytes(cut, bytes.substr(0, bytes.size() - 10));
  msg = error_of([&] { read_stl(cut); });
  EXPECT_NE(msg.find("truncated.stl"), std::string::npos) << msg;
  EXPECT_NE(msg.find("declares 4 triangles (284 bytes) but the file has 274 bytes"),
            std::string::npos)
      << msg;

  // Size field larger than the file.
  std::string big = bytes;
  const std::uint32_t n = 5;
  std::memcpy(big.data() + 80, &n, 4);
  const std::string wrong = tmp_path("wrong_count.stl");
  write_bytes(wrong, big);
  EXPECT_NE(error_of([&] { read_stl(wrong); }).find("declares 5 triangles"), std::string::npos);

  // Non-finite vertex: NaN in triangle 2, first vertex x.
  std::string nan = bytes;
  const float q = std::numeric_limits<float>::quiet_NaN();
  std::memcpy(nan.data() + 84 + 2 * 50 + 12, &q, 4);
  const std::string nan_path = tmp_path("nan.stl");
  write_bytes(nan_path, nan);
  msg = error_of([&] { read_stl(nan_path); });
  EXPECT_NE(msg.find("nan.stl: triangle 2 has a non-finite vertex"), std::string::npos) << msg;

  // Zero-area faces: a repeated vertex, and three collinear points.
  const std::string facet =
      "facet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1 "
      "0\nendloop\nendfacet\n";
  const std::string zero = tmp_path("zero.stl");
  write_bytes(zero, "solid z\n" + facet +
                        "facet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 1 0 "
                        "0\nendloop\nendfacet\nendsolid\n");
  msg = error_of([&] { read_stl(zero); });
  EXPECT_NE(msg.find("zero.stl: triangle 1 has zero area"), std::string::npos) << msg;
  write_bytes(zero,
              "solid z\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 1 1\nvertex 2 2 "
              "2\nendloop\nendfacet\nendsolid\n");
  EXPECT_NE(error_of([&] { read_stl(zero); }).find("triangle 0 has zero area"), std::string::npos);

  // Sizes no body has: a triangle of 1e-39 m (it passed the sliver test, then collapsed to a
  // point when the origin shift was applied) and a scale that overflows the area to infinity.
  write_bytes(zero, "solid z\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 2e-39 0 0\nvertex 0 2e-39 "
                    "0\nendloop\nendfacet\nendsolid\n");
  msg = error_of([&] { read_stl(zero); });
  EXPECT_NE(msg.find("triangle 0 has zero area or is smaller than 1e-09 m"), std::string::npos) << msg;
  write_bytes(zero, "solid z\n" + facet + "endsolid\n");
  msg = error_of([&] { read_stl(zero, 1e300); });
  EXPECT_NE(msg.find("more than 1e+04 m from the origin: a wrong unit or scale?"), std::string::npos) << msg;
  EXPECT_EQ(read_stl(zero, 1e-3).size(), 1u);  // a millimetre triangle is fine

  // Empty mesh.
  const std::string empty = tmp_path("empty.stl");
  write_bytes(empty, "solid nothing\nendsolid nothing\n");
  msg = error_of([&] { read_stl(empty); });
  EXPECT_NE(msg.find("empty.stl: STL file holds no triangles"), std::string::npos) << msg;
  std::string header_only(84, '\0');
  write_bytes(empty, header_only);
  EXPECT_NE(error_of([&] { read_stl(empty); }).find("no triangles"), std::string::npos);

  // ASCII syntax error, reported with its line.
  const std::string bad = tmp_path("syntax.stl");
  write_bytes(bad,
              "solid s\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 zero\nvertex 0 1 "
              "0\nendloop\nendfacet\nendsolid\n");
  msg = error_of([&] { read_stl(bad); });
  EXPECT_NE(msg.find("syntax.stl:5: expected a number, got 'zero'"), std::string::npos) << msg;
  write_bytes(bad, "solid s\n" + facet.substr(0, facet.find("endloop")) +
                       "vertex 1 1 1\nendloop\nendfacet\nendsolid\n");
  EXPECT_NE(error_of([&] { read_stl(bad); }).find("exactly 3 vertices, this one has 4"),
            std::string::npos);

  // Too short to be anything.
  write_bytes(bad, "hello");
  EXPECT_NE(error_of([&] { read_stl(bad); }).find("not an STL file"), std::string::npos);

  EXPECT_NE(error_of([&] { write_stl(tmp_path("none.stl"), TriangleMesh{}); }).find("no triangles"),
            std::string::npos);
}

}  // namespace
}  // namespace helica
