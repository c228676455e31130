#include "geometry/summary.hpp"

#include <fmt/format.h>

#include <cmath>

#include "core/error.hpp"
#include "geometry/grouser.hpp"
#include "geometry/mesh_check.hpp"

namespace helica {

namespace {

nlohmann::ordered_json vec_json(const Vec3& v) { return {v.x(), v.y(), v.z()}; }
std::string vec_text(const Vec3& v, double unit = 1.0) {
  return fmt::format("[{:.6g}, {:.6g}, {:.6g}]", v.x() / unit, v.y() / unit, v.z() / unit);
}

}  // namespace

ShapeSummary summarize_shape(const BodyShape& body, std::optional<double> slip,
                             std::optional<double> sinkage) {
  ShapeSummary s;
  auto& j = s.json;
  auto row = [&](std::string label, std::string value) {
    s.rows.emplace_back(std::move(label), std::move(value));
  };
  const MeshCheck c = check_mesh(body.mesh);
  const BoundingBox b = bounding_box(body.mesh);

  j["kind"] = body_kind_name(body.kind);
  row("kind", body_kind_name(body.kind));
  j["triangles"] = c.triangles;
  j["vertices"] = c.vertices;
  row("triangles", fmt::format("{} ({} vertices)", c.triangles, c.vertices));
  j["watertight"] = c.watertight();
  j["outward"] = c.closed_outward();
  row("watertight", c.watertight()
                        ? (c.closed_outward() ? "yes, outward-wound" : "yes, but inward-wound")
                        : fmt::format("no ({} open, {} non-manifold, {} misoriented edges)",
                                      c.boundary_edges, c.nonmanifold_edges, c.misoriented_edges));
  j["area_m2"] = c.area;
  row("surface area", fmt::format("{:.6g} m^2 ({:.4g} cm^2)", c.area, c.area * 1e4));
  j["volume_m3"] = c.volume;
  row("mesh volume", fmt::format("{:.6g} m^3 ({:.4g} cm^3; sum over overlapping parts)", c.volume,
                                 c.volume * 1e6));
  j["bbox_min_m"] = vec_json(b.min);
  j["bbox_max_m"] = vec_json(b.max);
  j["bbox_size_m"] = vec_json(b.size());
  row("bounding box", fmt::format("{} .. {} cm", vec_text(b.min, 0.01), vec_text(b.max, 0.01)));
  row("size", fmt::format("{} cm", vec_text(b.size(), 0.01)));
  j["max_edge_m"] = c.max_edge_length;
  row("longest edge", fmt::format("{:.4g} mm", c.max_edge_length * 1e3));
  j["spin_axis"] = vec_json(body.spin_axis);
  row("spin axis (body frame)", vec_text(body.spin_axis));

  if (body.screw) {
    const ScrewParams& p = *body.screw;
    auto& k = j[body_kind_name(BodyKind::screw)];
    k["name"] = p.name;
    k["pitch_m"] = p.pitch;
    k["outer_radius_m"] = p.outer_radius;
    k["inner_radius_m"] = p.inner_radius;
    k["length_m"] = p.length;
    k["blades"] = p.blades;
    k["blade_thickness_m"] = p.blade_thickness;
    k["handedness"] = p.right_handed ? "right" : "left";
    k["hub"] = p.hub;
    k["nose_cone_length_m"] = p.nose_cone_length;
    k["helix_angle_deg"] = helix_angle_deg(p);
    k["blade_area_m2"] = screw_blade_area(p);
    k["solid_volume_m3"] = screw_solid_volume(p);
    k["segments_per_turn"] = p.segments_per_turn;
    k["radial_segments"] = p.radial_segments;
    const double sag = p.outer_radius * (1.0 - std::cos(kPi / p.segments_per_turn));
    k["tip_chord_sag_m"] = sag;
    if (!p.name.empty()) row("name", p.name);
    row(body_kind_name(BodyKind::screw), fmt::format("pitch {:.4g} cm, r_o {:.4g} cm, r_i {:.4g} cm, length {:.4g} cm, {} "
                             "blade(s) {:.3g} mm thick, "
                             "{}-handed{}{}",
                             p.pitch * 100, p.outer_radius * 100, p.inner_radius * 100,
                             p.length * 100, p.blades, p.blade_thickness * 1e3,
                             p.right_handed ? "right" : "left", p.hub ? ", hub" : ", no hub",
                             p.nose_cone_length > 0 ? fmt::format(", nose cone {:.4g} cm at +z",
                                                                  p.nose_cone_length * 100)
                                                    : std::string()));
    row("helix angle (from axis, at r_o)", fmt::format("{:.2f} deg", helix_angle_deg(p)));
    row("blade area (one side, all blades)",
        fmt::format("{:.6g} m^2 (analytic)", screw_blade_area(p)));
    row("solid volume (union)", fmt::format("{:.6g} m^3 (analytic)", screw_solid_volume(p)));
    row("resolution",
        fmt::format(
            "{} segments per turn ({:.3g} deg, tip chord sag {:.3g} mm), {} radial segments",
            p.segments_per_turn, 360.0 / p.segments_per_turn, sag * 1e3, p.radial_segments));
  }
  const bool grousered = body.wheel && body.wheel->grousers != GrouserType::none;
  if ((slip || sinkage) && !grousered)
    throw Error(
        "--slip/--sinkage give the grouser-spacing condition: only for wheels with grousers");
  if (slip.has_value() != sinkage.has_value())
    throw Error("give both --slip and --sinkage for the grouser-spacing condition");
  if (body.wheel) {
    const WheelParams& w = *body.wheel;
    auto& k = j[body_kind_name(BodyKind::wheel)];
    k["name"] = w.name;
    k["diameter_m"] = w.diameter;
    k["width_m"] = w.width;
    k["grousers"] = to_string(w.grousers);
    if (!w.name.empty()) row("name", w.name);
    row(body_kind_name(BodyKind::wheel), fmt::format("diameter {:.4g} cm, width {:.4g} cm, {} segments around",
                             w.diameter * 100, w.width * 100, w.circumferential_segments));
    if (grousered) {
      k["grouser_count"] = w.grouser_count;
      k["grouser_height_m"] = w.grouser_height;
      k["grouser_thickness_m"] = w.grouser_thickness;
      row("grousers",
          fmt::format("{} {}, {:.4g} cm high, {:.3g} mm thick", w.grouser_count,
                      w.grousers == GrouserType::straight ? "straight plates" : "bihelix windings",
                      w.grouser_height * 100, w.grouser_thickness * 1e3));
      if (w.grousers == GrouserType::bihelix) {
        k["band_width_m"] = w.bihelix_band_width;
        k["wrap_deg"] = bihelix_wrap_rad(w) * 180 / kPi;
        k["helix_angle_deg"] = bihelix_helix_angle_rad(w) * 180 / kPi;
        row("bihelix",
            fmt::format(
                "middle band {:.4g} cm, each half wraps {:.2f} deg at {:.2f} deg from the axle",
                w.bihelix_band_width * 100, bihelix_wrap_rad(w) * 180 / kPi,
                bihelix_helix_angle_rad(w) * 180 / kPi));
      }
      if (slip && sinkage) {
        const double phi =
            max_grouser_spacing_rad(*slip, w.grouser_height / w.radius(), *sinkage / w.radius());
        const int n = min_grouser_count(*slip, w.radius(), w.grouser_height, *sinkage);
        k["slip"] = *slip;
        k["sinkage_m"] = *sinkage;
        k["max_spacing_deg"] = phi * 180 / kPi;
        k["min_grouser_count"] = n;
        row("spacing condition",
            fmt::format(
                "slip {:.3g}, sinkage {:.4g} cm: spacing < {:.2f} deg, at least {} grousers", *slip,
                *sinkage * 100, phi * 180 / kPi, n));
        if (w.grousers == GrouserType::straight)
          row("  this wheel", w.grouser_count >= n
                                  ? fmt::format("{} grousers: meets it", w.grouser_count)
                                  : fmt::format("{} grousers: too few", w.grouser_count));
      }
    }
  }
  if (body.kind == BodyKind::mesh) {
    j[body_kind_name(BodyKind::mesh)] = {{"file", body.mesh_file}, {"scale", body.mesh_scale}};
    row("file", fmt::format("{} (scale {:g})", body.mesh_file, body.mesh_scale));
  }
  return s;
}

}  // namespace helica
