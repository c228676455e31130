// Reads a DEM simulation from a TOML config: medium (grain shapes, sizes, material), container,
// bed, time step (checked against the Rayleigh time), run and output settings.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "analysis/steady_state.hpp"
#include "dem/model.hpp"
#include "materials/material.hpp"

namespace helica {

class ConfigTable;

class ConfigDocument;

struct GrainComponent {
  std::uint32_t shape = 0;   // index into DemModel::shapes (nominal size)
  int material = 0;
  double nominal_size = 0;   // the size the shape was built at, m
  SizeDistribution size;     // sampled size; scale = size / nominal_size
  double fraction = 1;       // number fraction of this component
};

struct MediumSpec {
  std::vector<GrainComponent> components;
  double mean_size = 0;  // number-weighted mean nominal size, m
  double max_extent = 0; // largest grain's bounding diameter, m
};

struct ContainerSpec {
  enum class Kind { box, cylinder } kind = Kind::box;
  Vec3 min = Vec3::Zero(), max = Vec3::Zero();  // box
  bool open_top = true;                          // box: no plane at max.z
  Vec3 centre = Vec3::Zero(), axis = Vec3::UnitZ();  // cylinder
  double radius = 0, length = 0;                     // cylinder (end caps at +-length/2)
  int material = 0;
  Vec3 bbox_min() const;
  Vec3 bbox_max() const;
  bool contains(const Vec3& x, double margin) const;  // with `margin` clearance from walls
  double floor_z() const;
};

struct BedSpec {
  double fill_height = 0;        // target surface height (world z), m
  std::string file;              // checkpoint of the settled bed (absolute path)
  std::uint64_t seed = 1;
  double settle_time_max = 3.0;  // s of simulated time
  double settle_speed = 0;       // rms grain speed under which the bed is at rest, m/s
  double lattice_spacing = 1.1;  // insertion lattice spacing in units of the largest grain extent
  double insertion_fraction = 0.62;  // solid fraction assumed to size the number of grains
  double settle_drag_rate = 0;   // 1/s viscous drag after the free fall (0: none)
};

struct OutputSpec {
  std::string directory;          // absolute
  double series_interval = 1e-3;  // s between time-series rows
  double vtk_interval = 0;        // s between particle snapshots (0: only the final one)
  double checkpoint_interval = 0.05;  // s of simulated time between checkpoints
  double progress_interval = 5;   // wall-clock s between progress lines
};

struct TimeStepReport {
  double rayleigh_time = 0;   // of the smallest sphere, s
  double smallest_radius = 0; // m
  std::string material;
  double time_step = 0;
  double fraction = 0;        // time_step / rayleigh_time
  double max_fraction = 0.4;  // refuse above this unless allowed
  bool unsafe_allowed = false;
  double hertz_time = 0;      // Hertz duration for the smallest grain at impact_speed
  double impact_speed = 1.0;
};

// [sweep]: the speeds `helica sweep` runs the config at (SPEC S1: 30-105 RPM), and the body
// whose rpm they replace (empty: the config's only mesh body).
struct SweepSpec {
  std::vector<double> rpm;
  std::string body;
};

struct DemSetup {
  DemModel model;
  MaterialLibrary library;
  MediumSpec medium;
  ContainerSpec container;
  BedSpec bed;
  OutputSpec output;
  TimeStepReport time_step;
  double duration = 0;      // [simulation] duration, s
  SteadyOptions steady;     // [analysis]: steady-state detection of the body loads (SPEC section 8)
  SweepSpec sweep;          // [sweep]
  // Per mesh body: [[bodies]] top_below_surface (m), NaN when the pose is absolute.
  std::vector<double> body_top_below_surface;
  std::string config_path;
  std::string config_hash;
};

// The rms grain speed under which a bed counts as at rest when [bed] settle_speed is not given:
// 1 % of sqrt(g d) for gravity magnitude g (m/s^2) and mean grain size d (m).
double default_settle_speed(double gravity, double mean_grain_size);
// The speed under which a grain beyond the active region freezes when [simulation]
// active_rest_speed is not given: 0.1 sqrt(g d), the bed's own limit on its fastest grain.
double default_active_rest_speed(double gravity, double mean_grain_size);
// The Verlet skin when [simulation] skin is not given, as a fraction of the mean grain size:
// 0.1 without an active region, 0.3 with one (fewer rebuilds of the whole bed; docs/dem.md).
inline constexpr double kDefaultSkin = 0.1;
inline constexpr double kActiveRegionSkin = 0.3;

// Builds everything; throws helica::Error naming file, line and key on any bad input,
// including a time step above the safe bound (unless allow_unsafe_time_step = true).
DemSetup read_dem_setup(const ConfigDocument& doc, const std::string& output_override = "");

// Moves every mesh body that has a top_below_surface so that its highest point (at the initial
// pose) lies that far below surface_z, the measured surface of the settled bed; pose and
// spin-axis point move together, vertically. Returns each body's shift (0 for the others),
// which a restart applies again with shift_bodies.
std::vector<double> place_bodies_below_surface(DemSetup& setup, double surface_z);
void shift_bodies(DemSetup& setup, const std::vector<double>& dz);

// Fills the bed's walls for the container (planes, cylinder) into the model.
void add_container_walls(const ContainerSpec& c, DemModel& model);

// The noise-scaled steady tolerance of a table that sets a steady criterion ([analysis],
// [vehicle]): steady_noise_sigmas (0 = off) and steady_max_tolerance (>= steady_tolerance).
void read_noise_scaling(const ConfigTable& table, SteadyOptions& options);

}  // namespace helica
