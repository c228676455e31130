#include "io/vtk.hpp"

#include <bit>
#include <cctype>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>
#include <string>

#include <gtest/gtest.h>
#include <unistd.h>

#include "core/error.hpp"
#include "../test_support.hpp"

namespace helica {
namespace {

namespace fs = std::filesystem;

// A fresh folder per test (named after the test and the process, so parallel ctest runs
// never share files), removed when the test ends.
class Scratch {
 public:
  explicit Scratch(const std::string& name)
      : dir_(fs::temp_directory_path() /
             ("helica_vtk_" + name + "_" + std::to_string(::getpid()))) {
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  ~Scratch() {
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }
  Scratch(const Scratch&) = delete;
  Scratch& operator=(const Scratch&) = delete;
  fs::path operator/(const std::string& name) const { return dir_ / name; }

 private:
  fs::path dir_;
};

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::size_t count(const std::string& text, const std::string& what) {
  std::size_t n = 0;
  for (std::size_t pos = text.find(what); pos != std::string::npos; pos = text.find(what, pos + 1))
    ++n;
  return n;
}

// The whitespace-separated numbers inside the DataArray named `name`.
std::vector<double> array_values(const std::string& xml, const std::string& name) {
  const std::size_t tag = xml.find("Name=\"" + name + "\"");
  if (tag == std::string::npos) return {};
  const std::size_t begin = xml.find('>', tag) + 1;
  const std::size_t end = xml.find("</DataArray>", begin);
  std::istringstream in(xml.substr(begin, end - begin));
  std::vector<double> v;
  double x;
  while (in >> x) v.push_back(x);
  return v;
}

std::string fmt_name(const std::string& stem, const std::string& tag) {
  return stem + "_" + tag + ".vtp";
}

TEST(Vtk, ParticlesFileHasCountsArraysAndExactValues) {
  const Scratch dir("particles");
  const std::string path = (dir / "p.vtp").string();
  const std::vector<Vec3> pos = {{0.1, 0.2, 0.3}, {-1.0, 2.5, 1e-3}, {0.0, 0.0, 1.0 / 3.0}};
  const std::vector<double> radii = {1e-3, 1e-3, 2e-3};
  VtkField vel{"velocity_m_s", 3, {1, 2, 3, 4, 5, 6, 7, 8, 9}};
  VtkField id{"id", 1, {7, 8, 9}};
  write_particles_vtp(path, pos, radii, {vel, id});
  EXPECT_FALSE(testing_support::temporary_left_beside(path));
  const std::string xml = slurp(path);
  EXPECT_EQ(xml.rfind("<?xml version=\"1.0\"?>\n<VTKFile type=\"PolyData\"", 0), 0u);
  EXPECT_NE(xml.find("NumberOfPoints=\"3\" NumberOfVerts=\"3\""), std::string::npos);
  EXPECT_EQ(count(xml, "<DataArray"), 6u);  // radius, 2 fields, Points, connectivity, offsets
  EXPECT_EQ(count(xml, "<DataArray"), count(xml, "</DataArray>"));
  EXPECT_NE(xml.find("Name=\"velocity_m_s\" NumberOfComponents=\"3\""), std::string::npos);

  const auto points = array_values(xml, "Points");
  ASSERT_EQ(points.size(), 9u);
  EXPECT_EQ(points[5], 1e-3);
  EXPECT_EQ(points[8], 1.0 / 3.0);  // full precision survives
  EXPECT_EQ(array_values(xml, "radius"), radii);
  EXPECT_EQ(array_values(xml, "velocity_m_s"), vel.values);
  EXPECT_EQ(array_values(xml, "connectivity"), (std::vector<double>{0, 1, 2}));
  EXPECT_EQ(array_values(xml, "offsets"), (std::vector<double>{1, 2, 3}));
}

TEST(Vtk, EmptyParticleSetIsStillAValidFile) {
  const Scratch dir("empty");
  const std::string path = (dir / "p.vtp").string();
  write_particles_vtp(path, {}, {}, {});
  const std::string xml = slurp(path);
  EXPECT_NE(xml.find("NumberOfPoints=\"0\""), std::string::npos);
  EXPECT_NE(xml.find("</VTKFile>"), std::string::npos);
}

TEST(Vtk, ParticleInputErrorsNameFileAndField) {
  const Scratch dir("particle_errors");
  const std::string path = (dir / "p.vtp").string();
  const std::vector<Vec3> pos = {{0, 0, 0}, {1, 0, 0}};
  EXPECT_THROW(write_particles_vtp(path, pos, {1.0}, {}), Error);
  try {
    write_particles_vtp(path, pos, {1.0, 1.0}, {VtkField{"force_N", 3, {1, 2, 3}}});
    FAIL() << "short field accepted";
  } catch (const Error& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find(path), std::string::npos) << msg;
    EXPECT_NE(msg.find("force_N"), std::string::npos) << msg;
    EXPECT_NE(msg.find("need 6"), std::string::npos) << msg;
  }
  EXPECT_THROW(write_particles_vtp(path, pos, {1.0, 1.0}, {VtkField{"radius", 1, {1, 2}}}), Error);
  EXPECT_THROW(write_particles_vtp(path, pos, {1.0, 1.0}, {VtkField{"", 1, {1, 2}}}), Error);
  EXPECT_THROW(write_particles_vtp(path, pos, {1.0, 1.0}, {VtkField{"a", 0, {}}}), Error);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(write_particles_vtp(path, {{0, nan, 0}}, {1.0}, {}), Error);
  EXPECT_THROW(write_particles_vtp(path, pos, {1.0, 1.0}, {VtkField{"a", 1, {1, nan}}}), Error);
  EXPECT_FALSE(fs::exists(path));
}

TEST(Vtk, MeshIsPosedAndCarriesCellFields) {
  const Scratch dir("mesh");
  const std::string path = (dir / "m.vtp").string();
  const std::vector<Vec3> verts = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  const std::vector<std::array<std::uint32_t, 3>> tris = {{0, 2, 1}, {0, 1, 3}, {0, 3, 2},
                                                          {1, 2, 3}};
  // 90 degrees about z, then shifted: (1,0,0) -> (0,1,0) + (10,20,30).
  Mat3 rot;
  rot << 0, -1, 0, 1, 0, 0, 0, 0, 1;
  const Vec3 shift(10, 20, 30);
  write_mesh_vtp(path, verts, tris, {VtkField{"pressure_Pa", 1, {1, 2, 3, 4}}}, rot, shift);
  const std::string xml = slurp(path);
  EXPECT_NE(xml.find("NumberOfPoints=\"4\""), std::string::npos);
  EXPECT_NE(xml.find("NumberOfPolys=\"4\""), std::string::npos);
  const auto p = array_values(xml, "Points");
  ASSERT_EQ(p.size(), 12u);
  EXPECT_EQ((std::vector<double>(p.begin() + 3, p.begin() + 6)), (std::vector<double>{10, 21, 30}));
  EXPECT_EQ((std::vector<double>(p.begin() + 6, p.begin() + 9)), (std::vector<double>{9, 20, 30}));
  EXPECT_EQ(array_values(xml, "connectivity"),
            (std::vector<double>{0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3}));
  EXPECT_EQ(array_values(xml, "offsets"), (std::vector<double>{3, 6, 9, 12}));
  EXPECT_EQ(array_values(xml, "pressure_Pa"), (std::vector<double>{1, 2, 3, 4}));
  EXPECT_NE(xml.find("<CellData>"), std::string::npos);

  // Default pose is the identity.
  write_mesh_vtp(path, verts, tris, {});
  const auto q = array_values(slurp(path), "Points");
  ASSERT_EQ(q.size(), 12u);
  EXPECT_EQ(q[3], 1.0);
  EXPECT_EQ(q[4], 0.0);
}

TEST(Vtk, MeshRejectsBadIndicesAndFieldSizes) {
  const Scratch dir("mesh_errors");
  const std::string path = (dir / "m.vtp").string();
  const std::vector<Vec3> verts = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  try {
    write_mesh_vtp(path, verts, {{0, 1, 3}}, {});
    FAIL() << "bad index accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("vertex 3"), std::string::npos) << e.what();
  }
  EXPECT_THROW(write_mesh_vtp(path, verts, {{0, 1, 2}}, {VtkField{"a", 1, {1, 2}}}), Error);
  EXPECT_FALSE(fs::exists(path));
}

// Decodes base64 independently of the writer (RFC 4648 alphabet, '=' padding).
std::vector<unsigned char> decode_base64(const std::string& text) {
  const std::string alphabet =
      "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::vector<unsigned char> out;
  unsigned acc = 0;
  int bits = 0;
  for (char c : text) {
    if (c == '=' || std::isspace(static_cast<unsigned char>(c))) continue;
    const auto v = alphabet.find(c);
    if (v == std::string::npos) ADD_FAILURE() << "not base64: " << c;
    acc = (acc << 6) | static_cast<unsigned>(v);
    bits += 6;
    if (bits >= 8) {
      bits -= 8;
      out.push_back(static_cast<unsigned char>((acc >> bits) & 0xFF));
    }
  }
  return out;
}

// The payload of a base64 DataArray: checks the UInt64 byte-count header, returns the values.
template <class T>
std::vector<T> binary_values(const std::string& xml, const std::string& name) {
  const std::size_t tag = xml.find("Name=\"" + name + "\"");
  EXPECT_NE(tag, std::string::npos) << name;
  if (tag == std::string::npos) return {};
  EXPECT_NE(xml.substr(tag, xml.find('>', tag) - tag).find("format=\"binary\""), std::string::npos);
  const std::size_t begin = xml.find('>', tag) + 1;
  const std::size_t end = xml.find("</DataArray>", begin);
  const auto bytes = decode_base64(xml.substr(begin, end - begin));
  std::uint64_t header = 0;
  EXPECT_GE(bytes.size(), 8u);
  for (int i = 7; i >= 0; --i) header = (header << 8) | bytes[i];  // little-endian
  EXPECT_EQ(header, bytes.size() - 8) << name;
  std::vector<T> values((bytes.size() - 8) / sizeof(T));
  std::memcpy(values.data(), bytes.data() + 8, values.size() * sizeof(T));  // host is little-endian
  return values;
}

TEST(Vtk, Base64EncodingCarriesTheSameValuesBitForBit) {
  static_assert(std::endian::native == std::endian::little, "test decodes in host order");
  const Scratch dir("base64");
  // 1, 2 and 3 particles exercise every base64 padding case; 1/3 and 1e-7 need all 17 digits.
  for (std::size_t n : {1u, 2u, 3u, 50u}) {
    std::vector<Vec3> pos;
    std::vector<double> radii, speed;
    for (std::size_t i = 0; i < n; ++i) {
      pos.emplace_back(1.0 / 3.0 + i, -1e-7 * i, 0.1 * i);
      radii.push_back(1e-3 + 1e-9 * i);
      speed.push_back(std::sqrt(2.0) * i);
    }
    const std::string a = (dir / "a.vtp").string(), b = (dir / "b.vtp").string();
    write_particles_vtp(a, pos, radii, {VtkField{"speed_m_s", 1, speed}}, VtkEncoding::ascii);
    write_particles_vtp(b, pos, radii, {VtkField{"speed_m_s", 1, speed}}, VtkEncoding::base64);
    const std::string xa = slurp(a), xb = slurp(b);
    for (const char* name : {"Points", "radius", "speed_m_s"})
      EXPECT_EQ(binary_values<double>(xb, name), array_values(xa, name)) << name << " n=" << n;
    const auto conn = binary_values<std::int64_t>(xb, "connectivity");
    const auto offs = binary_values<std::int64_t>(xb, "offsets");
    ASSERT_EQ(conn.size(), n);
    EXPECT_EQ(conn.back(), static_cast<std::int64_t>(n - 1));
    EXPECT_EQ(offs.back(), static_cast<std::int64_t>(n));
  }
  const std::string m = (dir / "m.vtp").string();
  write_mesh_vtp(m, {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}}, {{0, 1, 2}}, {VtkField{"p_Pa", 1, {2.5}}},
                 Mat3::Identity(), Vec3(0, 0, 1), VtkEncoding::base64);
  const std::string xm = slurp(m);
  EXPECT_EQ(binary_values<double>(xm, "Points"), (std::vector<double>{0, 0, 1, 1, 0, 1, 0, 1, 1}));
  EXPECT_EQ(binary_values<std::int64_t>(xm, "connectivity"), (std::vector<std::int64_t>{0, 1, 2}));
  EXPECT_EQ(binary_values<std::int64_t>(xm, "offsets"), (std::vector<std::int64_t>{3}));
  EXPECT_EQ(binary_values<double>(xm, "p_Pa"), (std::vector<double>{2.5}));
}

// Leaves one file of each kind in the build folder so they can be opened in ParaView or
// checked with `pvpython tests/io/paraview_check.py <build>/vtk_samples` (not run by CTest,
// which must not depend on ParaView being installed).
TEST(Vtk, WritesSampleFilesForParaView) {
  const fs::path out = fs::path(HELICA_BINARY_DIR) / "vtk_samples";
  const std::vector<Vec3> pos = {{0, 0, 0}, {0.004, 0, 0}, {0.002, 0.003, 0}, {0.002, 0.001, 0.003}};
  const std::vector<double> radii = {2e-3, 2e-3, 1.5e-3, 1e-3};
  const VtkField vel{"velocity_m_s", 3, {0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, -1}};
  const std::vector<Vec3> verts = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  const std::vector<std::array<std::uint32_t, 3>> tris = {{0, 2, 1}, {0, 1, 3}, {0, 3, 2}, {1, 2, 3}};
  const VtkField pressure{"pressure_Pa", 1, {1, 2, 3, 4}};
  PvdCollection pvd((out / "particles.pvd").string());
  for (auto [enc, tag] : {std::pair{VtkEncoding::ascii, "ascii"}, {VtkEncoding::base64, "base64"}}) {
    const std::string p = (out / fmt_name("particles", tag)).string();
    write_particles_vtp(p, pos, radii, {vel}, enc);
    write_mesh_vtp((out / fmt_name("mesh", tag)).string(), verts, tris, {pressure},
                   Mat3::Identity(), Vec3(0, 0, -1), enc);
    pvd.add(enc == VtkEncoding::ascii ? 0.0 : 0.5, p);
    EXPECT_NE(slurp(p).find("NumberOfPoints=\"4\""), std::string::npos);
  }
  pvd.write();
  EXPECT_EQ(count(slurp(out / "particles.pvd"), "<DataSet "), 2u);
}

TEST(Pvd, CollectionListsFramesRelativeToItsFolder) {
  const Scratch dir("pvd");
  const std::string pvd_path = (dir / "particles.pvd").string();
  PvdCollection pvd(pvd_path);
  pvd.add(0.0, (dir / "frames/p_0.vtp").string());
  pvd.add(0.005, (dir / "frames/p_1.vtp").string());
  pvd.add(0.01, "/elsewhere/a&b.vtp");
  pvd.write();
  const std::string xml = slurp(pvd_path);
  EXPECT_NE(xml.find("type=\"Collection\""), std::string::npos);
  EXPECT_EQ(count(xml, "<DataSet "), 3u);
  EXPECT_NE(xml.find("timestep=\"0.005\" group=\"\" part=\"0\" file=\"frames/p_1.vtp\""),
            std::string::npos)
      << xml;
  EXPECT_NE(xml.find("file=\"/elsewhere/a&amp;b.vtp\""), std::string::npos) << xml;

  // After a restart from a checkpoint at t = 0.005 the later frame is dropped.
  PvdCollection again = PvdCollection::resume(pvd_path, 0.005);
  ASSERT_EQ(again.entries().size(), 2u);
  EXPECT_EQ(again.entries()[1].first, 0.005);
  EXPECT_EQ(again.entries()[1].second, "frames/p_1.vtp");
  EXPECT_TRUE(PvdCollection::resume((dir / "none.pvd").string(), 1.0).entries().empty());
  EXPECT_THROW(pvd.add(std::numeric_limits<double>::infinity(), "x.vtp"), Error);
  {
    std::ofstream bad(dir / "bad.pvd");
    bad << "<Collection>\n    <DataSet timestep=\"0.1x\" file=\"a.vtp\"/>\n";
  }
  try {
    PvdCollection::resume((dir / "bad.pvd").string(), 1.0);
    FAIL() << "bad timestep accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("bad.pvd:2"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace helica
