// `helica geometry CONFIG`: builds the body shape a config describes, prints its summary and
// optionally writes the mesh as STL and the summary as JSON, so users can inspect the geometry.
#include <fmt/format.h>

#include <memory>
#include <optional>
#include <string>

#include "cli/commands.hpp"
#include "geometry/body.hpp"
#include "geometry/stl.hpp"
#include "geometry/summary.hpp"
#include "io/atomic_file.hpp"
#include "io/config.hpp"
#include "io/config_sections.hpp"

namespace helica::cli {

namespace {

struct GeometryArgs {
  std::string config;
  std::string stl;
  std::string json;
  bool ascii = false;
  double slip = -1.0;
  double sinkage = -1.0;
};

int run_geometry(const GeometryArgs& a) {
  const ConfigDocument doc = ConfigDocument::from_file(a.config);
  check_top_level(doc.root());
  const BodyShape body = read_body_shape(doc.root());
  const std::optional<double> slip = a.slip >= 0.0 ? std::optional<double>(a.slip) : std::nullopt;
  const std::optional<double> sinkage =
      a.sinkage >= 0.0 ? std::optional<double>(a.sinkage) : std::nullopt;
  ShapeSummary s = summarize_shape(body, slip, sinkage);
  s.json["config"] = a.config;
  std::size_t width = 0;
  for (const auto& [label, value] : s.rows) width = std::max(width, label.size());
  fmt::print("geometry of {}\n", a.config);
  for (const auto& [label, value] : s.rows) fmt::print("  {:<{}}  {}\n", label, width, value);
  if (!a.stl.empty()) {
    write_stl(a.stl, body.mesh, !a.ascii);
    fmt::print("wrote {} ({} STL, {} triangles, metres)\n", a.stl, a.ascii ? "ASCII" : "binary",
               body.mesh.size());
  }
  if (!a.json.empty()) {
    write_file_atomic(a.json, s.json.dump(2) + "\n");
    fmt::print("wrote {}\n", a.json);
  }
  return 0;
}

}  // namespace

void register_geometry_commands(CLI::App& app, CommandSet& commands) {
  auto args = std::make_shared<GeometryArgs>();
  CLI::App* sub = app.add_subcommand(
      "geometry", "Build a body shape ([screw], [wheel] or [mesh]) and summarise it");
  sub->add_option("config", args->config, "TOML config with one of [screw], [wheel], [mesh]")
      ->required();
  sub->add_option("--stl", args->stl, "write the mesh to this STL file (metres)");
  sub->add_flag("--ascii", args->ascii, "write ASCII STL instead of binary");
  sub->add_option("--json", args->json, "write the summary to this JSON file");
  sub->add_option("--slip", args->slip,
                  "wheel slip (fraction, 0..1) for the grouser-spacing condition")
      ->check(CLI::Range(0.0, 0.999999));
  sub->add_option("--sinkage", args->sinkage,
                  "wheel sinkage in metres for the grouser-spacing condition")
      ->check(CLI::NonNegativeNumber);
  commands.add(sub, [args] { return run_geometry(*args); });
}

}  // namespace helica::cli
