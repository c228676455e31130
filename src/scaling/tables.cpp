#include "scaling/tables.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <fstream>
#include <limits>
#include <optional>
#include <set>
#include <sstream>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "core/error.hpp"
#include "core/text.hpp"
#include "core/types.hpp"

namespace helica::scaling {

namespace {

std::string trim(std::string_view s) {
  std::size_t a = 0, b = s.size();
  while (a < b && std::isspace(static_cast<unsigned char>(s[a]))) ++a;
  while (b > a && std::isspace(static_cast<unsigned char>(s[b - 1]))) --b;
  return std::string(s.substr(a, b - a));
}

std::vector<std::string> split_line(const std::string& line, const std::string& where) {
  std::vector<std::string> out;
  std::string cur;
  bool quoted = false;
  for (std::size_t i = 0; i < line.size(); ++i) {
    const char ch = line[i];
    if (quoted) {
      if (ch == '"' && i + 1 < line.size() && line[i + 1] == '"') {
        cur += '"';
        ++i;
      } else if (ch == '"') {
        quoted = false;
      } else {
        cur += ch;
      }
    } else if (ch == '"') {
      quoted = true;
    } else if (ch == ',') {
      out.push_back(trim(cur));
      cur.clear();
    } else {
      cur += ch;
    }
  }
  if (quoted) throw Error(fmt::format("{}: unterminated quoted field", where));
  out.push_back(trim(cur));
  return out;
}

double parse_number(const std::string& cell, const std::string& where, const std::string& column) {
  double v = 0.0;
  const char* b = cell.data();
  const char* e = b + cell.size();
  auto [p, ec] = std::from_chars(b, e, v);
  if (cell.empty() || ec != std::errc() || p != e || !std::isfinite(v)) {
    throw Error(fmt::format("{}: column '{}': '{}' is not a number", where, column, cell));
  }
  return v;
}

std::vector<double> parse_list(const std::string& cell, const std::string& where, const std::string& column) {
  std::vector<double> out;
  std::stringstream ss(cell);
  std::string item;
  while (std::getline(ss, item, ';')) out.push_back(parse_number(trim(item), where, column));
  return out;
}

double positive(double v, const std::string& where, const std::string& column, const char* unit) {
  if (!(v > 0.0)) throw Error(fmt::format("{}: column '{}': must be > 0 {}, got {}", where, column, unit, v));
  return v;
}

std::string fmt_mass(double m) { return fmt::format("{:g}kg", m); }

}  // namespace

int CsvFile::column(const std::string& name) const {
  for (std::size_t i = 0; i < header.size(); ++i) {
    if (header[i] == name) return static_cast<int>(i);
  }
  return -1;
}

int CsvFile::require_column(const std::string& name) const {
  const int c = column(name);
  if (c < 0) {
    throw Error(fmt::format("{}: missing column '{}' (columns present: {})", path, name, fmt::join(header, ", ")));
  }
  return c;
}

CsvFile parse_csv(const std::string& text, const std::string& path) {
  CsvFile f;
  f.path = path;
  // Spreadsheets save UTF-8 with a byte-order mark, which is no part of the first column's name.
  const std::string_view bom = "\xEF\xBB\xBF";
  std::stringstream ss(text.compare(0, bom.size(), bom) == 0 ? text.substr(bom.size()) : text);
  std::string line;
  int lineno = 0;
  while (std::getline(ss, line)) {
    ++lineno;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    const std::string t = trim(line);
    if (t.empty() || t[0] == '#') continue;
    const std::string where = fmt::format("{}:{}", path, lineno);
    auto cells = split_line(line, where);
    if (f.header.empty()) {
      std::set<std::string> names;
      for (const auto& h : cells) {
        if (h.empty()) throw Error(fmt::format("{}: empty column name in the header", where));
        if (!names.insert(h).second) throw Error(fmt::format("{}: column '{}' appears twice", where, h));
      }
      f.header = std::move(cells);
      continue;
    }
    if (cells.size() != f.header.size()) {
      throw Error(fmt::format("{}: {} fields but the header has {} columns", where, cells.size(), f.header.size()));
    }
    f.rows.push_back({lineno, std::move(cells)});
  }
  if (f.header.empty()) throw Error(fmt::format("{}: no header line (the file is empty or all comments)", path));
  return f;
}

CsvFile read_csv(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw IoError(fmt::format("{}: cannot open file", path));
  std::stringstream ss;
  ss << in.rdbuf();
  return parse_csv(ss.str(), path);
}

std::vector<Design> parse_design_table(const std::string& text, const std::string& path, double gravity) {
  const CsvFile f = parse_csv(text, path);
  const bool screw = f.column("pitch") >= 0;
  if (!screw && f.column("diameter") < 0) {
    throw Error(fmt::format("{}: a design table needs a 'pitch' column (screws) or a 'diameter' column (wheels); "
                            "columns present: {}",
                            path, fmt::join(f.header, ", ")));
  }
  const int c_name = f.require_column("name");
  const int c_rpm = f.require_column("rpm_list");
  const int c_mass = f.require_column("craft_mass_kg");
  std::vector<Design> out;
  std::set<std::string> names;
  for (const auto& row : f.rows) {
    const std::string where = fmt::format("{}:{}", path, row.line);
    const auto cell = [&](int c) -> const std::string& { return row.cells[c]; };
    const auto num = [&](const char* col, bool required) -> double {
      const int c = required ? f.require_column(col) : f.column(col);
      if (c < 0 || cell(c).empty()) {
        if (required) throw Error(fmt::format("{}: column '{}': value is required", where, col));
        return 0.0;
      }
      return positive(parse_number(cell(c), where, col), where, col, "m");
    };
    const std::string name = cell(c_name);
    if (name.empty()) throw Error(fmt::format("{}: column 'name': value is required", where));
    if (!names.insert(name).second) throw Error(fmt::format("{}: design '{}' appears twice", where, name));
    std::vector<double> rpm = cell(c_rpm).empty() ? std::vector<double>{} : parse_list(cell(c_rpm), where, "rpm_list");
    for (double w : rpm) positive(w, where, "rpm_list", "rpm");
    std::vector<double> masses =
        cell(c_mass).empty() ? std::vector<double>{} : parse_list(cell(c_mass), where, "craft_mass_kg");
    for (double m : masses) positive(m, where, "craft_mass_kg", "kg");

    Design d;
    if (screw) {
      int blades = 0;
      const int c_bl = f.column("blades");
      if (c_bl >= 0 && !cell(c_bl).empty()) {
        const double b = parse_number(cell(c_bl), where, "blades");
        if (b < 1 || b != std::floor(b)) throw Error(fmt::format("{}: column 'blades': must be a whole number >= 1, got {}", where, b));
        blades = static_cast<int>(b);
      }
      d = make_screw(name, num("pitch", true), num("outer_radius", true), num("inner_radius", false),
                     num("length", true), 1.0, rpm_to_rad_s(rpm), gravity, blades);
    } else {
      d = make_wheel(name, num("diameter", true), num("width", true), 1.0, rpm_to_rad_s(rpm), gravity,
                     num("grouser_height", false));
    }
    d.mass.reset();
    try {
      validate(d);
    } catch (const Error& e) {
      throw Error(fmt::format("{}: {}", where, e.what()));
    }
    if (masses.empty()) {
      out.push_back(d);
    } else if (masses.size() == 1) {
      d.mass = masses[0];
      out.push_back(d);
    } else {
      for (double m : masses) {
        Design v = d;
        v.mass = m;
        v.name = name + "@" + fmt_mass(m);
        out.push_back(v);
      }
    }
  }
  if (out.empty()) throw Error(fmt::format("{}: the table has no designs", path));
  return out;
}

std::vector<Design> read_design_table(const std::string& path, double gravity) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw IoError(fmt::format("{}: cannot open file", path));
  std::stringstream ss;
  ss << in.rdbuf();
  return parse_design_table(ss.str(), path, gravity);
}

std::vector<Design> find_designs(const std::vector<Design>& table, const std::string& name,
                                 const std::string& table_path) {
  std::vector<Design> out;
  std::vector<std::string> all;
  for (const auto& d : table) {
    all.push_back(d.name);
    if (d.name == name || d.name.rfind(name + "@", 0) == 0) out.push_back(d);
  }
  if (out.empty()) {
    const std::string hint = closest_match(name, all);
    throw Error(fmt::format("{}: no design named '{}'{} (designs: {})", table_path, name,
                            hint.empty() ? "" : fmt::format(", did you mean '{}'?", hint), fmt::join(all, ", ")));
  }
  return out;
}

std::vector<Run> parse_runs(const std::string& text, const std::string& path) {
  const CsvFile f = parse_csv(text, path);
  const std::vector<std::string> known = {"design", "rpm", "omega_rad_s", "power_W", "velocity_m_s",
                                          "note", "motor", "source"};
  for (const auto& h : f.header) {
    if (std::find(known.begin(), known.end(), h) == known.end()) {
      const std::string hint = closest_match(h, known);
      throw Error(fmt::format("{}: unknown column '{}'{} (runs columns: design, rpm or omega_rad_s, power_W, "
                              "velocity_m_s, motor; ignored: note, source)",
                              path, h, hint.empty() ? "" : fmt::format(", did you mean '{}'?", hint)));
    }
  }
  const int c_design = f.require_column("design");
  const int c_rpm = f.column("rpm");
  const int c_omega = f.column("omega_rad_s");
  if (c_rpm < 0 && c_omega < 0) {
    throw Error(fmt::format("{}: missing column 'rpm' (or 'omega_rad_s') (columns present: {})", path,
                            fmt::join(f.header, ", ")));
  }
  if (c_rpm >= 0 && c_omega >= 0) throw Error(fmt::format("{}: give either 'rpm' or 'omega_rad_s', not both", path));
  const int c_power = f.require_column("power_W");
  const int c_vel = f.column("velocity_m_s");
  const int c_motor = f.column("motor");
  std::vector<Run> out;
  for (const auto& row : f.rows) {
    const std::string where = fmt::format("{}:{}", path, row.line);
    Run r;
    r.where = where;
    r.design = row.cells[c_design];
    if (r.design.empty()) throw Error(fmt::format("{}: column 'design': value is required", where));
    if (c_rpm >= 0) {
      r.omega = rpm_to_rad_s(positive(parse_number(row.cells[c_rpm], where, "rpm"), where, "rpm", "rpm"));
    } else {
      r.omega = positive(parse_number(row.cells[c_omega], where, "omega_rad_s"), where, "omega_rad_s", "rad/s");
    }
    r.power = parse_number(row.cells[c_power], where, "power_W");
    r.velocity = std::numeric_limits<double>::quiet_NaN();
    if (c_vel >= 0 && !row.cells[c_vel].empty()) r.velocity = parse_number(row.cells[c_vel], where, "velocity_m_s");
    if (c_motor >= 0) r.motor = row.cells[c_motor];
    out.push_back(r);
  }
  if (out.empty()) throw Error(fmt::format("{}: no runs (only a header)", path));
  return out;
}

namespace {

// A number, or a steady-state object {"mean_<unit>": x, ...} as steady_to_json writes it.
std::optional<double> summary_value(const nlohmann::json& j, const std::string& key, const std::string& unit,
                                    const std::string& where) {
  const std::string plain = key + "_" + unit;
  if (j.contains(plain)) {
    if (!j[plain].is_number()) throw Error(fmt::format("{}: '{}' must be a number", where, plain));
    return j[plain].get<double>();
  }
  if (j.contains(key)) {
    const auto& o = j[key];
    const std::string mean = "mean_" + unit;
    if (!o.is_object() || !o.contains(mean) || !o[mean].is_number()) {
      throw Error(fmt::format("{}: '{}' must be a steady-state object with '{}'", where, key, mean));
    }
    if (o.contains("steady") && o["steady"].is_boolean() && !o["steady"].get<bool>()) {
      throw Error(fmt::format("{}: '{}' is not steady (steady = false); a scaling comparison needs steady means",
                              where, key));
    }
    return o[mean].get<double>();
  }
  return std::nullopt;
}

Run summary_run(const nlohmann::json& j, const std::string& where) {
  if (!j.is_object()) throw Error(fmt::format("{}: a run summary must be a JSON object", where));
  Run r;
  r.where = where;
  if (!j.contains("design") || !j["design"].is_string()) {
    throw Error(fmt::format("{}: missing string 'design' (the design name the run belongs to)", where));
  }
  r.design = j["design"].get<std::string>();
  if (j.contains("rpm") && j["rpm"].is_number()) {
    r.omega = rpm_to_rad_s(j["rpm"].get<double>());
  } else if (j.contains("omega_rad_s") && j["omega_rad_s"].is_number()) {
    r.omega = j["omega_rad_s"].get<double>();
  } else {
    throw Error(fmt::format("{}: missing number 'rpm' or 'omega_rad_s'", where));
  }
  if (!(r.omega > 0.0)) throw Error(fmt::format("{}: the speed must be > 0", where));
  const auto p = summary_value(j, "power", "W", where);
  if (!p) throw Error(fmt::format("{}: missing 'power_W' (or a steady 'power' object with 'mean_W')", where));
  r.power = *p;
  r.velocity = summary_value(j, "velocity", "m_s", where).value_or(std::numeric_limits<double>::quiet_NaN());
  if (j.contains("motor")) {
    if (!j["motor"].is_string()) throw Error(fmt::format("{}: 'motor' must be a string label", where));
    r.motor = j["motor"].get<std::string>();
  }
  return r;
}

}  // namespace

std::vector<Run> parse_run_summaries(const std::string& text, const std::string& path) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text);
  } catch (const nlohmann::json::parse_error& e) {
    throw Error(fmt::format("{}: JSON syntax error: {}", path, e.what()));
  }
  std::vector<Run> out;
  if (j.is_array()) {
    for (std::size_t i = 0; i < j.size(); ++i) out.push_back(summary_run(j[i], fmt::format("{}[{}]", path, i)));
  } else {
    out.push_back(summary_run(j, path));
  }
  if (out.empty()) throw Error(fmt::format("{}: no runs (empty array)", path));
  return out;
}

std::vector<Run> read_runs(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw IoError(fmt::format("{}: cannot open file", path));
  std::stringstream ss;
  ss << in.rdbuf();
  if (path.size() > 5 && path.substr(path.size() - 5) == ".json") return parse_run_summaries(ss.str(), path);
  return parse_runs(ss.str(), path);
}

std::vector<std::string> run_plausibility_warnings(const std::vector<Run>& runs) {
  constexpr double kSlip = 30;  // speeds in a table span a few times; a unit slip is 1000
  std::vector<std::string> out;
  auto check = [&](const char* what, const char* unit, double Run::*field) {
    for (std::size_t i = 0; i < runs.size(); ++i) {
      std::vector<double> others;
      for (std::size_t j = 0; j < runs.size(); ++j) {
        const double v = runs[j].*field;
        if (j != i && runs[j].design == runs[i].design && runs[j].motor == runs[i].motor && std::isfinite(v)) {
          others.push_back(std::abs(v));
        }
      }
      const double v = std::abs(runs[i].*field);
      if (others.size() < 2 || !std::isfinite(v)) continue;
      // The lower median: with one slipped value among few, the upper one may be the slip.
      const std::size_t mid = (others.size() - 1) / 2;
      std::nth_element(others.begin(), others.begin() + static_cast<long>(mid), others.end());
      const double median = others[mid];
      if (median > 0 && (v > kSlip * median || v * kSlip < median)) {
        out.push_back(fmt::format("{}: {} = {:.6g} {} is {:.3g} times the median {:.6g} {} of the other runs of "
                                  "design '{}'{}: check its unit",
                                  runs[i].where, what, runs[i].*field, unit, v / median, median, unit, runs[i].design,
                                  runs[i].motor.empty() ? "" : fmt::format(" (motor {})", runs[i].motor)));
      }
    }
  };
  check("power_W", "W", &Run::power);
  check("velocity_m_s", "m/s", &Run::velocity);
  return out;
}

std::vector<Run> runs_of(const std::vector<Run>& runs, const std::string& design, const std::string& source) {
  std::vector<Run> out;
  std::set<std::string> names;
  for (const auto& r : runs) {
    names.insert(r.design);
    if (r.design == design) out.push_back(r);
  }
  if (out.empty()) {
    throw Error(fmt::format("{}: no runs of design '{}' (designs with runs: {})", source, design,
                            fmt::join(names, ", ")));
  }
  return out;
}

std::vector<std::string> motors_of(const std::vector<Run>& runs) {
  std::vector<std::string> out;
  for (const auto& r : runs) {
    if (std::find(out.begin(), out.end(), r.motor) == out.end()) out.push_back(r.motor);
  }
  if (out.size() > 1 && std::find(out.begin(), out.end(), "") != out.end()) {
    throw Error("runs: some runs name a motor and some do not; label every run or none");
  }
  return out;
}

std::vector<Run> runs_of_motor(const std::vector<Run>& runs, const std::string& motor) {
  std::vector<Run> out;
  for (const auto& r : runs) {
    if (r.motor == motor) out.push_back(r);
  }
  return out;
}

}  // namespace helica::scaling
