#include "geometry/body.hpp"

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <filesystem>
#include <vector>

#include "core/error.hpp"
#include "core/units.hpp"
#include "geometry/stl.hpp"
#include "io/config.hpp"

namespace helica {

BodyShape read_body_shape(const ConfigTable& root) {
  std::vector<std::string> present;
  for (BodyKind k : kBodyKinds)
    if (root.has(body_kind_name(k))) present.emplace_back(body_kind_name(k));
  if (present.empty())
    root.fail("", "no body shape: give one of the tables [screw], [wheel] or [mesh]");
  if (present.size() > 1)
    root.fail(present[1], fmt::format("only one body shape per config, found [{}] and [{}]",
                                      present[0], present[1]));

  BodyShape body;
  body.kind = *body_kind_named(present[0]);
  const ConfigTable t = root.require_table(present[0]);
  if (body.kind == BodyKind::screw) {
    body.screw = read_screw(t);
    body.mesh = make_screw_mesh(*body.screw);
    body.spin_axis = Vec3::UnitZ();
  } else if (body.kind == BodyKind::wheel) {
    body.wheel = read_wheel(t);
    body.mesh = make_wheel_mesh(*body.wheel);
    body.spin_axis = Vec3::UnitY();
  } else {
    const std::string file = t.require_string("file");
    if (file.empty()) t.fail("file", "must name an STL file");
    // The file's length unit, as a factor (scale) or by name (unit); metres when neither.
    if (t.has("scale") && t.has("unit")) t.fail("unit", "give either scale (a factor) or unit (a name), not both");
    body.mesh_scale = t.get_positive("scale", 1.0);
    if (t.has("unit")) {
      const std::string unit = t.require_string("unit");
      const std::optional<double> metres = metres_per_length_unit(unit);
      if (!metres) {
        t.fail("unit", fmt::format("unknown length unit '{}' ({})", unit, fmt::join(length_unit_names(), ", ")));
      }
      body.mesh_scale = *metres;
    }
    const Vec3 axis = t.get_vec3("spin_axis", Vec3::UnitZ());
    if (!(axis.norm() > 0.0)) t.fail("spin_axis", "must be a non-zero vector");
    body.spin_axis = axis.normalized();
    const Vec3 origin = t.get_vec3("origin", Vec3::Zero());
    t.finish();
    body.mesh_file = t.get_path("file");
    try {
      body.mesh = read_stl(body.mesh_file, body.mesh_scale);
    } catch (const Error& e) {
      t.fail("file", e.what());
    }
    if (!origin.isZero()) {
      if (!(origin.cwiseAbs().maxCoeff() <= kMaxMeshCoordinate)) t.fail("origin", "lies more than 1e4 m from the origin");
      body.mesh.transform(Mat3::Identity(), -origin);
      try {
        check_triangles_have_area(body.mesh, body.mesh_file + " (moved by -origin)");
      } catch (const Error& e) {
        t.fail("origin", e.what());
      }
    }
  }
  return body;
}

}  // namespace helica
