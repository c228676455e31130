// Designs read from and written to the simulation config format ([environment], [vehicle],
// [screw] or [wheel], optional [scaling]), and from rows of design tables, for `helica scale`.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "geometry/screw.hpp"
#include "geometry/wheel.hpp"
#include "scaling/design.hpp"

namespace helica::scaling {

// A design with where it came from. Config designs keep the body parameters and the file text,
// so that a companion can be written with every other section unchanged.
struct DesignSource {
  Design design;
  std::string origin;                 // "file.toml" or "table.csv:NAME"
  std::string text;                   // config text (empty for table designs)
  std::optional<ScrewParams> screw;
  std::optional<WheelParams> wheel;
};

// Reads a config: gravity from [environment], mass and speeds from [vehicle] (read_scaling_vehicle), the
// body from [screw] or [wheel] (exactly one), bulk_density (kg/m^3) from the optional
// [scaling]. Other sections ([medium], [simulation], ...) are left to their owners.
DesignSource read_design_config(const std::string& path);
DesignSource parse_design_config(const std::string& text, const std::string& path);

// "file.toml" -> one config design; "table.csv:NAME" -> the table's designs named NAME (several
// for mass variants). `table_gravity` applies to table designs (tables hold no gravity).
std::vector<DesignSource> read_design_ref(const std::string& ref, double table_gravity = 9.81);

// The body parameters of `base` scaled by the law: lengths in the wheel plane (screw: every
// radial and axial outline length but the bladed length) by the size scalar, the wheel width,
// bihelix band and screw length by mass / size^2; the bihelix blade length so that each winding
// wraps the same angle. Counts, handedness and mesh resolution are unchanged.
ScrewParams scale_screw(const ScrewParams& base, const Scalars& sc, const std::string& name);
WheelParams scale_wheel(const WheelParams& base, const Scalars& sc, const std::string& name);

// The companion as a config file. With a config base, every section the scaling does not own is
// copied unchanged and [environment] gravity, [vehicle] mass and rpm and the [screw] / [wheel]
// table are replaced; a table base gives a minimal config (wheel tables do not say which
// grousers a wheel has: `grousers` must then be "none", "straight" or "bihelix").
// `header` lines become leading comments.
std::string companion_config(const DesignSource& base, const Design& companion, const Scalars& sc,
                             const std::vector<std::string>& header, const std::string& grousers = "");

// A gravity value for config files: the preset name when it matches one, else the magnitude.
std::string gravity_label(double g);

}  // namespace helica::scaling
