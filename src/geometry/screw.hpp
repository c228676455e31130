// Parametric Archimedes-screw pontoon: helicoid blades of finite thickness, optional hub and
// nose cone, as a watertight triangle mesh, plus the analytic area and volume it must match.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "geometry/mesh.hpp"

namespace helica {

class ConfigTable;

// Body frame: screw axis along +z, blades spanning z in [-length/2, +length/2]. Blade k's
// mid-surface is the helicoid x = r cos(theta + 2 pi k / blades), y = r sin(...),
// z = (pitch / 2 pi) theta (right-handed; left-handed is its mirror x -> -x), so blade 0
// contains the +x ray at z = 0. The nose cone, if any, sits on the +z end.
struct ScrewParams {
  double pitch = 0.0;              // axial advance per turn of one blade, m
  double outer_radius = 0.0;       // blade tip radius, m
  double inner_radius = 0.0;       // blade root = hub radius, m (config default: outer_radius / 5)
  double length = 0.0;             // axial length of the bladed part, m
  int blades = 2;                  // number of helices, equally spaced in angle (N1, N2, ...)
  double blade_thickness = 0.002;  // measured along the blade normal, m
  bool right_handed = true;
  bool hub = true;              // solid cylinder of inner_radius over the bladed length
  double nose_cone_length = 0;  // cone beyond z = +length/2; 0 = none, m
  double nose_cone_radius = 0;  // base radius of the cone; 0 = inner_radius, m
  int segments_per_turn = 72;   // angular resolution: facets per 2 pi of blade and hub
  int radial_segments = 4;      // facets across the blade from root to tip
  std::string name;             // label for summaries (e.g. "P4"); optional
};

// A problem with a parameter set: which config key and why.
struct ParamProblem {
  std::string key;
  std::string reason;
};
std::optional<ParamProblem> check_screw(const ScrewParams& s);

// The most triangles a generated screw or wheel may have (checked before generating it).
inline constexpr double kMaxGeneratedTriangles = 2e7;

// Reads the [screw] table (keys as the fields above; handedness = "right" | "left") and calls
// finish(), so unknown keys are rejected with a suggestion.
ScrewParams read_screw(const ConfigTable& screw_table);

// Helix angle at the outer edge measured from the axis: tan(angle) = 2 pi r_o / p.
double helix_angle_deg(const ScrewParams& s);

// Unit normal of blade 0's mid-surface at helicoid parameters (r, theta), for a right-handed
// screw: (p' sin theta, -p' cos theta, r) / sqrt(p'^2 + r^2), p' = p / 2 pi.
Vec3 helicoid_normal(double pitch, double r, double theta);

// Area of one side of a helicoid strip r in [r1, r2], theta range dtheta:
// dtheta * integral sqrt(p'^2 + r^2) dr, in closed form.
double helicoid_area(double pitch, double r1, double r2, double dtheta);
// One-side exposed area of all blades (r from inner_radius to outer_radius, full length).
double screw_blade_area(const ScrewParams& s);
// Volume of the solid union: blades (thickness x exposed area, exact for this construction),
// hub cylinder and nose cone; smooth surfaces, not the faceted mesh.
double screw_solid_volume(const ScrewParams& s);
// Axial thickness of a blade at radius r that gives the normal thickness blade_thickness.
double blade_axial_thickness(const ScrewParams& s, double r);
// Radius where the blade solids start: inner_radius, or slightly inside the hub when there is
// one, so that blade and hub overlap instead of sharing coincident faces.
double blade_root_radius(const ScrewParams& s);

// The parts as separate closed solids (blades in order k = 0..N-1, then hub and cone as one
// solid of revolution if present). Useful where hidden faces matter (e.g. RFT plates).
struct ScrewParts {
  std::vector<TriangleMesh> blades;
  std::optional<TriangleMesh> core;  // hub and/or nose cone
};
ScrewParts make_screw_parts(const ScrewParams& s);
// All parts concatenated: each part is closed and outward-wound, parts overlap where blades
// enter the hub. Throws helica::Error on invalid parameters.
TriangleMesh make_screw_mesh(const ScrewParams& s);
// Blade k's zero-thickness mid-surface (open helicoid strip, normals per helicoid_normal,
// mirrored for left-handed screws), r in [inner_radius, outer_radius].
TriangleMesh make_screw_blade_surface(const ScrewParams& s, int blade);

}  // namespace helica
