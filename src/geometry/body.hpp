// One body's shape from a config file: exactly one of [screw], [wheel] or [mesh] (an STL file),
// turned into a triangle mesh in the body frame together with the axis the body spins about.
#pragma once

#include <optional>
#include <string>

#include "core/types.hpp"
#include "geometry/body_kind.hpp"
#include "geometry/mesh.hpp"
#include "geometry/screw.hpp"
#include "geometry/wheel.hpp"

namespace helica {

class ConfigTable;

struct BodyShape {
  BodyKind kind = BodyKind::mesh;
  TriangleMesh mesh;               // body frame, metres
  Vec3 spin_axis = Vec3::UnitZ();  // unit vector, body frame (screw: +z, wheel: +y, mesh: config)
  std::optional<ScrewParams> screw;
  std::optional<WheelParams> wheel;
  std::string mesh_file;    // mesh: the STL path as resolved
  double mesh_scale = 1.0;  // mesh: factor applied to the file's coordinates
};

// Reads exactly one of the top-level tables [screw], [wheel] or [mesh]; the error names the
// config file when there is none or more than one. [mesh] keys: file (STL, relative to the
// config file that gives it unless absolute), scale (default 1: the file is in metres; 0.001
// for mm CAD) or unit ("m", "cm", "mm", "in"; not both), spin_axis (default [0, 0, 1], normalised), origin (default [0, 0, 0]: the point, in metres
// after scaling, that becomes the body-frame origin). Each table is finish()ed.
BodyShape read_body_shape(const ConfigTable& root);

}  // namespace helica
