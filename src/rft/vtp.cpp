#include "rft/vtp.hpp"

#include <fmt/format.h>

#include "core/error.hpp"
#include "core/units.hpp"
#include "io/atomic_file.hpp"

namespace helica {

namespace {

void array_header(std::string& out, const char* type, const char* name, int components) {
  out += fmt::format("        <DataArray type=\"{}\" Name=\"{}\" NumberOfComponents=\"{}\" format=\"ascii\">\n",
                     type, name, components);
}

}  // namespace

void write_rft_vtp(const std::string& path, const TriangleMesh& mesh, const Pose& pose,
                   const std::vector<PlateState>& plates) {
  if (plates.size() != mesh.size()) {
    throw Error(fmt::format("{}: RFT field has {} plates for a mesh of {} triangles", path,
                            plates.size(), mesh.size()));
  }
  std::string out;
  out.reserve(200 * mesh.size() + 64 * mesh.vertices.size());
  out += "<?xml version=\"1.0\"?>\n";
  out += "<VTKFile type=\"PolyData\" version=\"0.1\" byte_order=\"LittleEndian\">\n  <PolyData>\n";
  out += fmt::format("    <Piece NumberOfPoints=\"{}\" NumberOfVerts=\"0\" NumberOfLines=\"0\" "
                     "NumberOfStrips=\"0\" NumberOfPolys=\"{}\">\n",
                     mesh.vertices.size(), mesh.size());
  out += "      <Points>\n";
  array_header(out, "Float64", "position_m", 3);
  for (const auto& v : mesh.vertices) {
    const Vec3 w = pose.to_world(v);
    out += fmt::format("          {} {} {}\n", w.x(), w.y(), w.z());
  }
  out += "        </DataArray>\n      </Points>\n";
  out += "      <Polys>\n";
  array_header(out, "Int64", "connectivity", 1);
  for (const auto& t : mesh.triangles) out += fmt::format("          {} {} {}\n", t[0], t[1], t[2]);
  out += "        </DataArray>\n";
  array_header(out, "Int64", "offsets", 1);
  for (std::size_t i = 0; i < mesh.size(); ++i) out += fmt::format("          {}\n", 3 * (i + 1));
  out += "        </DataArray>\n      </Polys>\n";
  out += "      <CellData Vectors=\"stress_Pa\" Scalars=\"stress_magnitude_Pa\">\n";
  const auto vec_array = [&](const char* name, auto get) {
    array_header(out, "Float64", name, 3);
    for (std::size_t i = 0; i < plates.size(); ++i) {
      const Vec3 v = get(i);
      out += fmt::format("          {} {} {}\n", v.x(), v.y(), v.z());
    }
    out += "        </DataArray>\n";
  };
  const auto scalar_array = [&](const char* name, const char* type, auto get) {
    array_header(out, type, name, 1);
    for (std::size_t i = 0; i < plates.size(); ++i) out += fmt::format("          {}\n", get(i));
    out += "        </DataArray>\n";
  };
  const auto stress = [&](std::size_t i) -> Vec3 {
    const double a = mesh.area(i);
    return a > 0.0 ? Vec3(plates[i].force / a) : Vec3::Zero();
  };
  vec_array("force_N", [&](std::size_t i) { return plates[i].force; });
  vec_array("stress_Pa", stress);
  scalar_array("stress_magnitude_Pa", "Float64", [&](std::size_t i) { return stress(i).norm(); });
  scalar_array("depth_area_m3", "Float64", [&](std::size_t i) { return plates[i].depth_area; });
  scalar_array("submerged_area_m2", "Float64", [&](std::size_t i) { return plates[i].submerged_area; });
  scalar_array("beta_deg", "Float64", [&](std::size_t i) { return rad_to_deg(plates[i].beta); });
  scalar_array("gamma_deg", "Float64", [&](std::size_t i) { return rad_to_deg(plates[i].gamma); });
  scalar_array("leading", "Int32", [&](std::size_t i) { return plates[i].leading ? 1 : 0; });
  out += "      </CellData>\n    </Piece>\n  </PolyData>\n</VTKFile>\n";
  write_file_atomic(path, out);
}

}  // namespace helica
