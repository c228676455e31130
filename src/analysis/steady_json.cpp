#include "analysis/steady_json.hpp"

#include <cmath>

#include <fmt/format.h>

#include "core/error.hpp"

namespace helica {

nlohmann::json steady_to_json(const SteadyResult& r, const std::string& unit) {
  if (unit.empty()) throw Error("steady_to_json: the unit suffix must not be empty");
  nlohmann::json j;
  j["steady"] = r.steady;
  j["t_start_s"] = r.t_start;
  j["t_end_s"] = r.t_end;
  j[fmt::format("mean_{}", unit)] = r.mean;
  j[fmt::format("stddev_{}", unit)] = r.stddev;
  j["samples"] = r.samples;
  j["average_from_s"] = r.average_from;
  j["note"] = r.note;
  j["applied_tolerance"] = r.applied_tolerance;
  if (std::isfinite(r.window_noise)) j["window_noise"] = r.window_noise;
  return j;
}

nlohmann::json steady_options_json(const SteadyOptions& o) {
  nlohmann::json j{{"window_s", o.window_s}, {"tolerance", o.tolerance}, {"average_last_s", o.average_last_s}};
  if (o.noise_sigmas > 0) {
    j["noise_sigmas"] = o.noise_sigmas;
    j["max_tolerance"] = o.max_tolerance;
  }
  return j;
}

}  // namespace helica
