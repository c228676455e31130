#include "geometry/stl.hpp"

#include <fmt/format.h>

#include <array>
#include <bit>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <iterator>
#include <map>
#include <sstream>
#include <string_view>
#include <vector>

#include "core/error.hpp"
#include "io/read_file.hpp"
#include "io/atomic_file.hpp"

namespace helica {

namespace {

using Soup = std::vector<std::array<Vec3, 3>>;

static_assert(sizeof(float) == 4, "binary STL needs 32-bit floats");

float load_float_le(const char* p) {
  std::uint32_t u;
  std::memcpy(&u, p, 4);
  if constexpr (std::endian::native == std::endian::big) u = __builtin_bswap32(u);
  float f;
  std::memcpy(&f, &u, 4);
  return f;
}

void store_le(std::string& out, std::uint32_t u) {
  if constexpr (std::endian::native == std::endian::big) u = __builtin_bswap32(u);
  char b[4];
  std::memcpy(b, &u, 4);
  out.append(b, 4);
}

void store_float_le(std::string& out, float f) {
  std::uint32_t u;
  std::memcpy(&u, &f, 4);
  store_le(out, u);
}

// Keywords compared without case: some exporters write FACET, VERTEX, ...
bool is(std::string_view tok, std::string_view word) {
  if (tok.size() != word.size()) return false;
  for (std::size_t i = 0; i < tok.size(); ++i)
    if (std::tolower(static_cast<unsigned char>(tok[i])) != word[i]) return false;
  return true;
}

Soup parse_binary(const std::string& path, const std::string& bytes, std::uint32_t count) {
  Soup soup(count);
  for (std::uint32_t t = 0; t < count; ++t) {
    const char* rec = bytes.data() + 84 + 50 * static_cast<std::size_t>(t);
    for (int c = 0; c < 3; ++c)
      for (int d = 0; d < 3; ++d) soup[t][c][d] = load_float_le(rec + 12 + 12 * c + 4 * d);
  }
  (void)path;
  return soup;
}

// Token-by-token reader of the ASCII grammar (solid / facet normal / outer loop / vertex x3 /
// endloop / endfacet / endsolid), tracking line numbers for messages. Several solids in one
// file are accepted, as some exporters write them.
Soup parse_ascii(const std::string& path, const std::string& text) {
  Soup soup;
  std::size_t pos = 0;
  int line = 1;
  auto next = [&]() -> std::string_view {
    while (pos < text.size() && std::isspace(static_cast<unsigned char>(text[pos]))) {
      if (text[pos] == '\n') ++line;
      ++pos;
    }
    const std::size_t start = pos;
    while (pos < text.size() && !std::isspace(static_cast<unsigned char>(text[pos]))) ++pos;
    return std::string_view(text).substr(start, pos - start);
  };
  auto skip_line = [&] {
    while (pos < text.size() && text[pos] != '\n') ++pos;
  };
  auto fail = [&](const std::string& why) -> void {
    throw Error(fmt::format("{}:{}: {}", path, line, why));
  };
  auto number = [&]() {
    const std::string_view tok = next();
    double v = 0.0;
    const char* end = tok.data() + tok.size();
    auto [ptr, ec] = std::from_chars(tok.data(), end, v);
    if (tok.empty() || ec != std::errc() || ptr != end)
      fail(fmt::format("expected a number, got '{}'", tok));
    return v;
  };
  auto expect = [&](std::string_view word) {
    const std::string_view tok = next();
    if (!is(tok, word))
      fail(fmt::format("expected '{}', got '{}'", word, tok.empty() ? "end of file" : tok));
  };

  std::string_view tok = next();
  if (!is(tok, "solid")) fail("ASCII STL must start with 'solid'");
  skip_line();  // the solid's name, possibly with spaces
  for (;;) {
    tok = next();
    if (is(tok, "endsolid")) {
      skip_line();
      tok = next();
      if (tok.empty()) break;
      if (!is(tok, "solid")) fail(fmt::format("expected 'solid' or end of file, got '{}'", tok));
      skip_line();
      continue;
    }
    if (!is(tok, "facet"))
      fail(fmt::format("expected 'facet' or 'endsolid', got '{}'",
                       tok.empty() ? "end of file" : tok));
    expect("normal");
    for (int d = 0; d < 3; ++d) number();
    expect("outer");
    expect("loop");
    std::array<Vec3, 3> tri;
    int n = 0;
    for (;;) {
      tok = next();
      if (is(tok, "endloop")) break;
      if (!is(tok, "vertex"))
        fail(fmt::format("expected 'vertex' or 'endloop', got '{}'",
                         tok.empty() ? "end of file" : tok));
      Vec3 v;
      for (int d = 0; d < 3; ++d) v[d] = number();
      if (n < 3) tri[n] = v;
      ++n;
    }
    if (n != 3) fail(fmt::format("a facet needs exactly 3 vertices, this one has {}", n));
    expect("endfacet");
    soup.push_back(tri);
  }
  return soup;
}

bool starts_with_solid(const std::string& bytes) {
  std::size_t i = 0;
  while (i < bytes.size() && std::isspace(static_cast<unsigned char>(bytes[i]))) ++i;
  return bytes.size() >= i + 5 && is(std::string_view(bytes).substr(i, 5), "solid");
}

}  // namespace

TriangleMesh read_stl(const std::string& path, double scale) {
  if (!(scale > 0.0) || !std::isfinite(scale))
    throw Error(fmt::format("{}: STL scale must be a positive number, got {}", path, scale));
  // 2 GiB is a binary STL of 43 M triangles, far beyond any body a DEM run can resolve.
  return parse_stl(read_regular_file(path, "an STL file", std::uint64_t{2} << 30), path, scale);
}

TriangleMesh parse_stl(const std::string& bytes, const std::string& path, double scale) {
  if (!(scale > 0.0) || !std::isfinite(scale))
    throw Error(fmt::format("{}: STL scale must be a positive number, got {}", path, scale));

  Soup soup;
  std::uint64_t expected = 0;
  std::uint32_t count = 0;
  if (bytes.size() >= 84) {
    std::memcpy(&count, bytes.data() + 80, 4);
    if constexpr (std::endian::native == std::endian::big) count = __builtin_bswap32(count);
    expected = 84 + 50ull * count;
  }
  if (bytes.size() >= 84 && bytes.size() == expected) {
    soup = parse_binary(path, bytes, count);
  } else if (starts_with_solid(bytes) && bytes.find('\0') == std::string::npos) {
    // Text without NUL bytes; a binary file whose header happens to start with "solid" has
    // zero bytes in its records and falls through to the size check.
    soup = parse_ascii(path, bytes);
  } else if (bytes.size() >= 84) {
    throw Error(fmt::format(
        "{}: truncated or corrupt binary STL: the header declares {} triangles ({} bytes) "
        "but the file has {} bytes",
        path, count, expected, bytes.size()));
  } else {
    throw Error(fmt::format(
        "{}: not an STL file: {} bytes, too short for binary STL (84-byte header) and not "
        "ASCII (does not start with 'solid')",
        path, bytes.size()));
  }
  if (soup.empty()) throw Error(fmt::format("{}: STL file holds no triangles", path));

  TriangleMesh mesh;
  std::map<std::array<double, 3>, std::uint32_t> index;
  for (std::size_t t = 0; t < soup.size(); ++t) {
    std::array<std::uint32_t, 3> tri{};
    for (int c = 0; c < 3; ++c) {
      const Vec3& v = soup[t][c];
      if (!v.allFinite())
        throw Error(fmt::format("{}: triangle {} has a non-finite vertex ({}, {}, {})", path, t,
                                v.x(), v.y(), v.z()));
      // + 0.0 folds -0.0 into 0.0 so that both weld together.
      const std::array<double, 3> key{v.x() + 0.0, v.y() + 0.0, v.z() + 0.0};
      auto [it, inserted] = index.emplace(key, static_cast<std::uint32_t>(mesh.vertices.size()));
      if (inserted) {
        const Vec3 x = scale * v;
        if (!(x.cwiseAbs().maxCoeff() <= kMaxMeshCoordinate)) {
          throw Error(fmt::format("{}: triangle {} has a vertex ({:.4g}, {:.4g}, {:.4g}) m after scale {} , more than "
                                  "{:.0e} m from the origin: a wrong unit or scale?",
                                  path, t, x.x(), x.y(), x.z(), scale, kMaxMeshCoordinate));
        }
        mesh.vertices.push_back(x);
      }
      tri[c] = it->second;
    }
    mesh.triangles.push_back(tri);
  }
  check_triangles_have_area(mesh, path);
  return mesh;
}

void check_triangles_have_area(const TriangleMesh& mesh, const std::string& path) {
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
    const auto& tri = mesh.triangles[t];
    const Vec3 &a = mesh.vertices[tri[0]], &b = mesh.vertices[tri[1]], &c = mesh.vertices[tri[2]];
    const double longest = std::max({(b - a).squaredNorm(), (c - b).squaredNorm(), (a - c).squaredNorm()});
    const double twice_area = (b - a).cross(c - a).norm();
    // Relative to the triangle's size (a sliver), and absolute: below a nanometre no grain can
    // meet the triangle, and a coordinate shift (origin) may already have collapsed it.
    if (tri[0] == tri[1] || tri[1] == tri[2] || tri[0] == tri[2] || a == b || b == c || a == c ||
        !(twice_area > 1e-12 * longest) || !(longest >= kMinMeshEdge * kMinMeshEdge)) {
      throw Error(fmt::format("{}: triangle {} has zero area or is smaller than {:.0e} m (vertices ({}, {}, {}), "
                              "({}, {}, {}), ({}, {}, {}) m): a wrong unit or scale?",
                              path, t, kMinMeshEdge, a.x(), a.y(), a.z(), b.x(), b.y(), b.z(), c.x(), c.y(), c.z()));
    }
  }
}

void write_stl(const std::string& path, const TriangleMesh& mesh, bool binary) {
  if (mesh.size() == 0)
    throw Error(fmt::format("{}: refusing to write an STL file with no triangles", path));
  if (mesh.size() > 0xffffffffull)
    throw Error(fmt::format("{}: too many triangles for binary STL", path));
  std::string out;
  if (binary) {
    // The header must not begin with "solid", or readers may take the file for ASCII.
    std::string header = "helica binary STL, metres";
    header.resize(80, ' ');
    out.reserve(84 + 50 * mesh.size());
    out += header;
    store_le(out, static_cast<std::uint32_t>(mesh.size()));
    for (std::size_t t = 0; t < mesh.size(); ++t) {
      const Vec3 n = mesh.normal(t);
      for (int d = 0; d < 3; ++d) store_float_le(out, static_cast<float>(n[d]));
      for (int c = 0; c < 3; ++c)
        for (int d = 0; d < 3; ++d) store_float_le(out, static_cast<float>(mesh.vertex(t, c)[d]));
      out.append(2, '\0');  // attribute byte count
    }
  } else {
    out = "solid helica\n";
    for (std::size_t t = 0; t < mesh.size(); ++t) {
      const Vec3 n = mesh.normal(t);
      out += fmt::format("  facet normal {:.17g} {:.17g} {:.17g}\n    outer loop\n", n.x(), n.y(),
                         n.z());
      for (int c = 0; c < 3; ++c) {
        const Vec3 v = mesh.vertex(t, c);
        out += fmt::format("      vertex {:.17g} {:.17g} {:.17g}\n", v.x(), v.y(), v.z());
      }
      out += "    endloop\n  endfacet\n";
    }
    out += "endsolid helica\n";
  }
  write_file_atomic(path, out);
}

}  // namespace helica
