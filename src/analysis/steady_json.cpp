#include "analysis/steady_json.hpp"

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
  return j;
}

}  // namespace helica
