// The vehicle side of `helica info` and `helica run`: reading [vehicle] next to the DEM setup,
// and printing the craft's description and its steady-state results.
#pragma once

#include <memory>
#include <optional>

#include <nlohmann/json.hpp>

#include "dem/cosim.hpp"
#include "dem/setup.hpp"
#include "io/config.hpp"
#include "mbd/vehicle_spec.hpp"

namespace helica::cli {

// [vehicle] when present (marking its motors' bodies co-simulated in `setup`), else nothing.
std::optional<CraftSpec> read_vehicle_section(const ConfigDocument& doc, DemSetup& setup);
// The co-simulator for `helica run`, or null without a vehicle.
std::unique_ptr<CoSimulator> make_vehicle_cosim(const std::optional<CraftSpec>& vehicle, const DemSetup& setup);
void print_vehicle_info(const CraftSpec& vehicle);
void print_vehicle_results(const nlohmann::json& vehicle_summary);

}  // namespace helica::cli
