// JSON form of a steady-state result for summary.json, so that DEM, RFT and MBD summaries
// use the same keys: {"steady", "t_start_s", "t_end_s", "mean_<unit>", "stddev_<unit>", ...}.
#pragma once

#include <string>

#include <nlohmann/json.hpp>

#include "analysis/steady_state.hpp"

namespace helica {

// `unit` is the suffix of the quantity's unit as in CSV column names ("N", "N_m", "W",
// "m_s"); the mean and standard deviation keys carry it.
nlohmann::json steady_to_json(const SteadyResult& result, const std::string& unit);

// The criterion's settings as summaries state them: {"window_s", "tolerance", "average_last_s"},
// plus {"noise_sigmas", "max_tolerance"} when the tolerance is noise-scaled.
nlohmann::json steady_options_json(const SteadyOptions& options);

// Back from those forms (a result passed between processes as JSON); numbers written as null
// (NaN) come back as NaN. The index of the first averaged sample is not in the JSON (0).
SteadyResult steady_from_json(const nlohmann::json& j, const std::string& unit);
SteadyOptions steady_options_from_json(const nlohmann::json& j);
// A number of a JSON object, NaN when null.
double json_number(const nlohmann::json& j, const char* key);

}  // namespace helica
