// Mass, centre of mass and inertia tensor of a closed triangle mesh of uniform density, so that
// a generated screw or wheel (or CAD part) gets the same rigid-body data on the multibody side.
#pragma once

#include "core/types.hpp"
#include "geometry/mesh.hpp"

namespace helica {

struct SolidMassProperties {
  double volume = 0;             // m^3
  double mass = 0;               // kg
  Vec3 centre = Vec3::Zero();    // centre of mass, mesh frame, m
  Mat3 inertia = Mat3::Zero();   // about the centre of mass, mesh axes, kg m^2
};

// Exact for a closed, consistently outward-wound mesh (divergence theorem on each triangle,
// the polynomial integrals of Eberly's "Polyhedral Mass Properties"). Throws helica::Error when
// the enclosed volume is not positive (open or inward-wound mesh) or density is not positive.
SolidMassProperties mesh_mass_properties(const TriangleMesh& mesh, double density);

}  // namespace helica
