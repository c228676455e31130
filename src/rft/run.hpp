// The `helica rft` job: the same config as a DEM run plus [rft], analysed for its body kind,
// returned as a JSON summary and a printed report, with the per-plate field written on request.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "rft/plates.hpp"
#include "rft/surface.hpp"

namespace helica {

class ConfigTable;

// Everything [rft] holds, with defaults. See docs/rft.md for every key.
struct RftConfig {
  RftSettings settings;
  std::string zeta_source;  // "preset glass_beads", "config zeta", "penetration test", ...
  std::string coefficient_source = "built-in Li, Zhang & Goldman (2013) generic set";
  FreeSurface surface = FreeSurface::plane(0.0);
  bool two_sided = false;            // [mesh] bodies: open zero-thickness surface
  std::string screw_surface = "solid";  // full RFT on the solid screw, or "blades" mid-surfaces
  int slices = 10;
  int roll_steps = 36;        // screws: per turn; wheels: per grouser pitch (default 8 there)
  std::optional<int> wheel_roll_steps;
  bool convergence = true;
  // Scale zeta by |g| / 9.81 from [environment] gravity: RFT stresses are lithostatic-like
  // (proportional to rho g depth) and zeta is an Earth measurement. Off unless asked for.
  bool gravity_scaling = false;
  bool compare_blades = true;
  std::vector<double> sweep_depth;  // screw: depth of the body top below the surface, m
  std::vector<double> sweep_rpm;
  std::vector<double> sweep_slip;
};

// Reads [rft] (may be absent: pass nullptr) and calls finish() on it and its sub-tables.
RftConfig read_rft_config(const ConfigTable* rft_table);

struct RftRunOptions {
  std::string config_path;
  std::optional<std::string> json_path;
  std::optional<std::string> vtk_path;
  std::optional<std::string> model;  // overrides [rft] model
  std::optional<bool> convergence;   // overrides [rft] convergence
};

struct RftRunOutput {
  nlohmann::json summary;
  std::string report;
};

// Runs the job; writes the JSON and VTK files when asked (atomically). Throws helica::Error
// on bad input, naming file, key and reason.
RftRunOutput run_rft(const RftRunOptions& options);

}  // namespace helica
