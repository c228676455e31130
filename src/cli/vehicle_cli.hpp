// The vehicle side of `helica info` and `helica run`: reading [vehicle] next to the DEM setup,
// and printing the craft's description and its steady-state results.
#pragma once

#include <memory>
#include <optional>

#include "app/vehicle_result.hpp"
#include "dem/setup.hpp"
#include "io/config.hpp"
#include "mbd/vehicle_cosim.hpp"
#include "mbd/vehicle_spec.hpp"

namespace helica::cli {

// [vehicle] when present (marking its motors' bodies co-simulated in `setup`), else nothing.
std::optional<CraftSpec> read_vehicle_section(const ConfigDocument& doc, DemSetup& setup);
void print_vehicle_info(const CraftSpec& vehicle);
// The vehicle's results, or why there are none (`error`).
void print_vehicle_results(const VehicleResult* vehicle, const std::string& error);

}  // namespace helica::cli
