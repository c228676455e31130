#include "rft/coefficients.hpp"

#include <cmath>
#include <fstream>
#include <sstream>

#include <fmt/format.h>

#include "core/error.hpp"

namespace helica {

RftCoefficients li2013_generic() { return RftCoefficients{}; }

std::optional<double> rft_zeta_preset(std::string_view medium) {
  if (medium == "glass_beads") return 0.33 * kNewtonPerCubicCm;
  return std::nullopt;
}

std::vector<std::string> rft_medium_names() { return {"glass_beads"}; }

double zeta_from_penetration(double force_n, double depth_m, double area_m2) {
  if (!(force_n > 0.0) || !std::isfinite(force_n)) {
    throw Error(fmt::format("penetration test: force must be > 0 N, got {}", force_n));
  }
  if (!(depth_m > 0.0) || !std::isfinite(depth_m)) {
    throw Error(fmt::format("penetration test: depth must be > 0 m, got {}", depth_m));
  }
  if (!(area_m2 > 0.0) || !std::isfinite(area_m2)) {
    throw Error(fmt::format("penetration test: plate area must be > 0 m^2, got {}", area_m2));
  }
  return force_n / (depth_m * area_m2);
}

double zeta_from_penetration_slope(double slope_n_per_m, double area_m2) {
  if (!(slope_n_per_m > 0.0) || !std::isfinite(slope_n_per_m)) {
    throw Error(fmt::format("penetration test: slope must be > 0 N/m, got {}", slope_n_per_m));
  }
  if (!(area_m2 > 0.0) || !std::isfinite(area_m2)) {
    throw Error(fmt::format("penetration test: plate area must be > 0 m^2, got {}", area_m2));
  }
  return slope_n_per_m / area_m2;
}

namespace {

std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t\r");
  if (b == std::string::npos) return "";
  const auto e = s.find_last_not_of(" \t\r");
  return s.substr(b, e - b + 1);
}

std::vector<std::string> split_csv(const std::string& line) {
  std::vector<std::string> out;
  std::stringstream ss(line);
  std::string cell;
  while (std::getline(ss, cell, ',')) out.push_back(trim(cell));
  if (!line.empty() && line.back() == ',') out.emplace_back();
  return out;
}

}  // namespace

RftTable read_rft_table(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw IoError(fmt::format("{}: cannot open RFT coefficient table", path));
  RftTable table;
  std::map<std::string, double*> slots = {
      {"A00", &table.coefficients.A00}, {"A10", &table.coefficients.A10},
      {"B11", &table.coefficients.B11}, {"B01", &table.coefficients.B01},
      {"B-11", &table.coefficients.Bm11}, {"C11", &table.coefficients.C11},
      {"C01", &table.coefficients.C01}, {"C-11", &table.coefficients.Cm11},
      {"D10", &table.coefficients.D10}};
  std::map<std::string, bool> seen;
  std::string line;
  int line_no = 0;
  bool header = false;
  while (std::getline(in, line)) {
    ++line_no;
    const std::string t = trim(line);
    if (t.empty() || t[0] == '#') continue;
    const auto cells = split_csv(t);
    if (!header) {
      if (cells.size() < 3 || cells[0] != "coefficient" || cells[2] != "value") {
        throw Error(fmt::format("{}:{}: expected header 'coefficient,basis,value', got '{}'",
                                path, line_no, t));
      }
      header = true;
      continue;
    }
    if (cells.size() != 3) {
      throw Error(fmt::format("{}:{}: expected 3 columns, got {}", path, line_no, cells.size()));
    }
    double value = 0.0;
    try {
      std::size_t used = 0;
      value = std::stod(cells[2], &used);
      if (used != cells[2].size()) throw std::invalid_argument("trailing");
    } catch (const std::exception&) {
      throw Error(fmt::format("{}:{}: value '{}' of '{}' is not a number", path, line_no, cells[2],
                              cells[0]));
    }
    if (!std::isfinite(value)) {
      throw Error(fmt::format("{}:{}: value of '{}' must be finite", path, line_no, cells[0]));
    }
    const std::string& name = cells[0];
    if (name.rfind("zeta_", 0) == 0) {
      if (!(value > 0.0)) {
        throw Error(fmt::format("{}:{}: {} must be > 0 N/cm^3, got {}", path, line_no, name, value));
      }
      table.zeta[name.substr(5)] = value * kNewtonPerCubicCm;
      continue;
    }
    auto it = slots.find(name);
    if (it == slots.end()) {
      throw Error(fmt::format("{}:{}: unknown coefficient '{}' (expected A00, A10, B11, B01, B-11, "
                              "C11, C01, C-11, D10 or zeta_<medium>)", path, line_no, name));
    }
    if (seen[name]) throw Error(fmt::format("{}:{}: coefficient '{}' given twice", path, line_no, name));
    seen[name] = true;
    *it->second = value;
  }
  if (!header) throw Error(fmt::format("{}: no header line 'coefficient,basis,value'", path));
  for (const auto& [name, slot] : slots) {
    if (!seen[name]) throw Error(fmt::format("{}: coefficient '{}' is missing", path, name));
  }
  return table;
}

}  // namespace helica
