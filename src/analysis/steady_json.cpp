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

double json_number(const nlohmann::json& j, const char* key) {
  const nlohmann::json& v = j.at(key);
  return v.is_null() ? std::nan("") : v.get<double>();
}

SteadyResult steady_from_json(const nlohmann::json& j, const std::string& unit) {
  SteadyResult r;
  r.steady = j.at("steady").get<bool>();
  r.t_start = json_number(j, "t_start_s");
  r.t_end = json_number(j, "t_end_s");
  r.mean = json_number(j, fmt::format("mean_{}", unit).c_str());
  r.stddev = json_number(j, fmt::format("stddev_{}", unit).c_str());
  r.samples = j.at("samples").get<std::size_t>();
  r.average_from = json_number(j, "average_from_s");
  r.note = j.at("note").get<std::string>();
  r.applied_tolerance = json_number(j, "applied_tolerance");
  r.window_noise = j.contains("window_noise") ? json_number(j, "window_noise") : std::nan("");
  return r;
}

SteadyOptions steady_options_from_json(const nlohmann::json& j) {
  SteadyOptions o;
  o.window_s = json_number(j, "window_s");
  o.tolerance = json_number(j, "tolerance");
  o.average_last_s = json_number(j, "average_last_s");
  if (j.contains("noise_sigmas")) {
    o.noise_sigmas = json_number(j, "noise_sigmas");
    o.max_tolerance = json_number(j, "max_tolerance");
  }
  return o;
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
