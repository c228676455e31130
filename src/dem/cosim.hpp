// The interface through which a partner simulation (the multibody vehicle) drives co-simulated
// mesh bodies during `helica run`: called around every DEM step, checkpointed as opaque bytes.
#pragma once

#include <string>
#include <vector>

namespace helica {

class DemWorld;

class CoSimulator {
 public:
  virtual ~CoSimulator() = default;
  // A fresh run: the world holds the bed with the bodies carved in at their initial poses;
  // bed_surface_z is the undisturbed surface height (m) the sinkage is measured from.
  virtual void start(DemWorld& world, double bed_surface_z) = 0;
  // A restart: restores what save_state() returned and hands the poses to the world.
  virtual void restore(DemWorld& world, const std::string& saved_state) = 0;
  virtual std::string save_state() const = 0;
  // Around each DEM step: before_step may move the bodies, after_step reads their loads.
  virtual void before_step(DemWorld& world) = 0;
  virtual void after_step(const DemWorld& world) = 0;
  // After after_step: a reason to end the run here as complete (the vehicle reached the end of
  // its bed); empty to go on.
  virtual std::string end_reason(const DemWorld&) const { return {}; }
  // Extra series.csv columns (names with units) and their values now.
  virtual std::vector<std::string> series_columns() const = 0;
  virtual void append_series(const DemWorld& world, std::vector<double>& row) const = 0;
};

}  // namespace helica
