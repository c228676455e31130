// `helica scale design | check | predict | compare`: the granular scaling laws (GSL for wheels,
// HGSL for screws) from the command line, with tables for people and JSON for scripts.
#include <cmath>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "cli/commands.hpp"
#include "core/error.hpp"
#include "core/types.hpp"
#include "core/units.hpp"
#include "io/atomic_file.hpp"
#include "materials/gravity.hpp"
#include "scaling/check.hpp"
#include "scaling/compare.hpp"
#include "scaling/design_file.hpp"
#include "scaling/plot.hpp"
#include "scaling/solve.hpp"
#include "scaling/tables.hpp"

namespace helica::cli {

namespace {

using json = nlohmann::json;
using namespace helica::scaling;

const char* law_name(VehicleKind k) { return k == VehicleKind::wheel ? "GSL" : "HGSL"; }

std::string num(double v) { return fmt::format("{:.6g}", v); }
std::string pct(double v) { return std::isfinite(v) ? fmt::format("{:+.2f} %", 100.0 * v) : "-"; }
std::string opt_num(double v) { return std::isfinite(v) ? num(v) : "-"; }
json opt_json(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

// Values are printed in the units people read: rev/min for speeds, SI otherwise.
double shown(const std::string& unit, double v) { return unit == "rad/s" ? rad_s_to_rpm(v) : v; }
std::string shown_unit(const std::string& unit) { return unit == "rad/s" ? "rpm" : unit; }

void print_table(const std::vector<std::string>& header, const std::vector<std::vector<std::string>>& rows) {
  std::vector<std::size_t> w(header.size(), 0);
  for (std::size_t c = 0; c < header.size(); ++c) w[c] = header[c].size();
  for (const auto& r : rows) {
    for (std::size_t c = 0; c < r.size() && c < w.size(); ++c) w[c] = std::max(w[c], r[c].size());
  }
  const auto line = [&](const std::vector<std::string>& r) {
    std::string s = "  ";
    for (std::size_t c = 0; c < r.size(); ++c) s += fmt::format("{:<{}}  ", r[c], w[c]);
    while (!s.empty() && s.back() == ' ') s.pop_back();
    fmt::print("{}\n", s);
  };
  line(header);
  for (const auto& r : rows) line(r);
}

void write_json(const std::string& path, const json& j) {
  if (path.empty()) return;
  if (path == "-") {
    fmt::print("{}\n", j.dump(2));
    return;
  }
  write_file_atomic(path, j.dump(2) + "\n");
  fmt::print("wrote {}\n", path);
}

double parse_gravity(const std::string& text, const std::string& what) {
  if (auto g = gravity_preset(text)) return *g;
  std::size_t used = 0;
  double v = 0.0;
  try {
    v = std::stod(text, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used != text.size() || !(v > 0.0) || v > 1000.0) {
    throw Error(fmt::format("{}: '{}' is not a gravity: use earth, moon, mars, ceres or a magnitude in (0, 1000] m/s^2",
                            what, text));
  }
  return v;
}

std::vector<DesignSource> load(const std::string& ref, const std::string& gravity) {
  const double g = gravity.empty() ? 9.81 : parse_gravity(gravity, "--table-gravity");
  return read_design_ref(ref, g);
}

DesignSource load_one(const std::string& ref, const std::string& gravity) {
  auto all = load(ref, gravity);
  if (all.size() != 1) {
    std::vector<std::string> names;
    for (const auto& d : all) names.push_back(d.design.name);
    throw Error(fmt::format("{}: names {} designs (mass variants); pick one: {}", ref, all.size(), fmt::join(names, ", ")));
  }
  return all.front();
}

json scalars_json(VehicleKind k, const Scalars& s) {
  const auto n = scalar_names(k);
  return {{n[0], s.size}, {n[1], s.mass}, {n[2], s.gravity}};
}

std::string scalars_text(VehicleKind k, const Scalars& s) {
  const auto n = scalar_names(k);
  return fmt::format("{} = {}, {} = {}, {} = {}", n[0], num(s.size), n[1], num(s.mass), n[2], num(s.gravity));
}

json design_json(const Design& d, const std::string& origin) {
  json q = json::object();
  for (const auto& x : quantities(d)) {
    if (x.unit == "rad/s") continue;
    q[x.key] = x.value;
  }
  json j = {{"name", d.name}, {"origin", origin}, {"kind", kind_name(d.kind)}, {"quantities", q}};
  j["rpm"] = rad_s_to_rpm(d.omega);
  json g = json::array();
  for (const auto& x : groups(d)) g.push_back({{"name", x.name}, {"value", x.value}, {"held_by_law", x.held}});
  j["groups"] = g;
  if (!d.bulk_density) j["groups_density_note"] = fmt::format("groups use rho = {} kg/m^3 (no [scaling] bulk_density)", kReferenceDensity);
  return j;
}

// ---- scalar choices shared by design and predict -------------------------------------------

struct Choices {
  double r = NAN, s = NAN, q = NAN, a = NAN, b = NAN, c = NAN;
  std::vector<std::string> targets;  // KEY=VALUE
  std::string gravity;               // shortcut for --target gravity=...
  bool any() const {
    return std::isfinite(r) || std::isfinite(s) || std::isfinite(q) || std::isfinite(a) || std::isfinite(b) ||
           std::isfinite(c) || !targets.empty() || !gravity.empty();
  }
};

void add_choice_options(CLI::App* sub, const std::shared_ptr<Choices>& ch) {
  // A scalar beyond six decades either way is no scaled pair (and its powers overflow).
  sub->add_option("--r", ch->r, "wheel size scalar r (L' = r L)")->check(CLI::Range(1e-6, 1e6));
  sub->add_option("--s", ch->s, "wheel mass scalar s (M' = s M)")->check(CLI::Range(1e-6, 1e6));
  sub->add_option("--q", ch->q, "wheel gravity scalar q (g' = q g)")->check(CLI::Range(1e-6, 1e6));
  sub->add_option("--a", ch->a, "screw size scalar a (p' = a p)")->check(CLI::Range(1e-6, 1e6));
  sub->add_option("--b", ch->b, "screw mass scalar b (m' = b m)")->check(CLI::Range(1e-6, 1e6));
  sub->add_option("--c", ch->c, "screw gravity scalar c (g' = c g)")->check(CLI::Range(1e-6, 1e6));
  sub->add_option("--gravity", ch->gravity, "companion gravity: earth, moon, mars, ceres or m/s^2");
  sub->add_option("--target", ch->targets,
                  "KEY=VALUE target for the companion: any length of the body (diameter, pitch, outer_radius, ...), "
                  "width/length, mass (kg), gravity, power_ratio, velocity_ratio; repeatable");
}

std::vector<Constraint> constraints_of(const Design& base, const Choices& ch) {
  const bool wheel = base.kind == VehicleKind::wheel;
  std::vector<Constraint> cs;
  const double mine[3] = {wheel ? ch.r : ch.a, wheel ? ch.s : ch.b, wheel ? ch.q : ch.c};
  const double other[3] = {wheel ? ch.a : ch.r, wheel ? ch.b : ch.s, wheel ? ch.c : ch.q};
  const auto mine_n = scalar_names(base.kind);
  const auto other_n = scalar_names(wheel ? VehicleKind::screw : VehicleKind::wheel);
  for (int i = 0; i < 3; ++i) {
    if (std::isfinite(other[i])) {
      throw Error(fmt::format("--{} is a {} scalar but '{}' is a {}: use --{}", other_n[i], wheel ? "screw" : "wheel",
                              base.name, kind_name(base.kind), mine_n[i]));
    }
    if (std::isfinite(mine[i])) cs.push_back(scalar_constraint(base.kind, i, mine[i]));
  }
  if (!ch.gravity.empty()) cs.push_back(target_gravity(base, parse_gravity(ch.gravity, "--gravity")));
  for (const auto& t : ch.targets) {
    const auto eq = t.find('=');
    if (eq == std::string::npos || eq == 0 || eq + 1 == t.size()) {
      throw Error(fmt::format("--target '{}': expected KEY=VALUE, e.g. mass=2.59", t));
    }
    const std::string key = t.substr(0, eq), val = t.substr(eq + 1);
    if (key == "gravity") {
      cs.push_back(target_gravity(base, parse_gravity(val, "--target gravity")));
      continue;
    }
    double v = 0.0;
    std::size_t used = 0;
    try {
      v = std::stod(val, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used != val.size()) throw Error(fmt::format("--target {}: '{}' is not a number", key, val));
    if (key == "mass") cs.push_back(target_mass(base, v));
    else if (key == span_key(base.kind)) cs.push_back(target_span(base, v));
    else if (key == "power_ratio") cs.push_back(target_power_ratio(v));
    else if (key == "velocity_ratio") cs.push_back(target_velocity_ratio(v));
    else if (length_of(base, key)) cs.push_back(target_length(base, key, v));
    else {
      std::vector<std::string> keys;
      for (const auto& l : base.lengths) keys.push_back(l.key);
      throw Error(fmt::format("--target {}: not a quantity of {} '{}' (targets: {}, {}, mass, gravity, power_ratio, "
                              "velocity_ratio)",
                              key, kind_name(base.kind), base.name, fmt::join(keys, ", "), span_key(base.kind)));
    }
  }
  return cs;
}

void print_warnings(const std::vector<std::string>& w) {
  for (const auto& s : w) std::fprintf(stderr, "helica: warning: %s\n", s.c_str());
}

// ---- design ----------------------------------------------------------------------------------

struct DesignArgs {
  std::string base, table_gravity, name, output, json, grousers;
  std::vector<double> window;
};

int run_design(const DesignArgs& a, const Choices& ch) {
  const DesignSource src = load_one(a.base, a.table_gravity);
  const Design& base = src.design;
  if (!ch.any()) {
    throw Error("scale design: give scalars (--r --s --q for wheels, --a --b --c for screws), --gravity or --target "
                "KEY=VALUE");
  }
  const Solution sol = solve_scalars(base.kind, constraints_of(base, ch));
  const Scalars& sc = sol.scalars;
  const std::string name = a.name.empty() ? base.name + "-companion" : a.name;
  const Design comp = scale_design(base, sc, name);
  std::vector<std::string> warnings = plausibility_warnings(base);
  for (auto& w : plausibility_warnings(comp)) warnings.push_back(std::move(w));

  fmt::print("{} design: {} ({}) -> {}\n", law_name(base.kind), base.name, src.origin, name);
  fmt::print("scalars: {}{}\n", scalars_text(base.kind, sc),
             sol.defaulted.empty() ? "" : fmt::format("  ({} left at 1: not fixed by any choice)", fmt::join(sol.defaulted, ", ")));
  std::vector<std::vector<std::string>> rows;
  const auto qa = quantities(base), qb = quantities(comp);
  for (std::size_t i = 0; i < qa.size(); ++i) {
    const std::string key = qa[i].unit == "rad/s" ? fmt::format("speed {}", qa[i].key.substr(6, qa[i].key.size() - 7)) : qa[i].key;
    rows.push_back({key, shown_unit(qa[i].unit), num(shown(qa[i].unit, qa[i].value)), num(shown(qb[i].unit, qb[i].value)),
                    num(qb[i].value / qa[i].value)});
  }
  print_table({"quantity", "unit", base.name, name, "factor"}, rows);
  const double fp = factor(sc, exponents::power), fv = factor(sc, exponents::velocity), ft = factor(sc, exponents::time);
  fmt::print("predicted: power P'/P = {}, velocity V'/V = {}; time t'/t = {} for the same t sqrt(g/L)\n", num(fp),
             num(fv), num(ft));
  json jw = nullptr;
  if (!a.window.empty()) {
    if (a.window.size() != 2) throw Error("--window: give two times, T0 T1 (s)");
    const TimeWindow w = companion_window(base, comp, {a.window[0], a.window[1]});
    fmt::print("averaging window: base [{}, {}] s -> companion [{}, {}] s (t sqrt(g/L) from {} to {})\n",
               num(a.window[0]), num(a.window[1]), num(w.t0), num(w.t1), num(dimensionless_time(base, a.window[0])),
               num(dimensionless_time(base, a.window[1])));
    jw = {{"base_s", {a.window[0], a.window[1]}}, {"companion_s", {w.t0, w.t1}}};
  }
  print_warnings(warnings);

  if (!a.output.empty()) {
    std::vector<std::string> header = {
        fmt::format("{}: companion of {} ({}) written by `helica scale design`", name, base.name, src.origin),
        fmt::format("{} scalars {}; predicted P'/P = {}, V'/V = {}", law_name(base.kind), scalars_text(base.kind, sc),
                    num(fp), num(fv)),
        fmt::format("rpm are the exact speeds the law prescribes; average over times x {} for the same t sqrt(g/L)",
                    num(ft))};
    if (!src.text.empty()) {
      header.push_back("sections other than [environment], [vehicle] and the body are copied from the base unchanged:");
      header.push_back("check that the bed and container still fit the scaled body");
    }
    write_file_atomic(a.output, companion_config(src, comp, sc, header, a.grousers));
    fmt::print("wrote {}\n", a.output);
  }
  json speeds = json::array();
  for (std::size_t i = 0; i < base.omega.size(); ++i) {
    speeds.push_back({{"base_rpm", rad_s_to_rpm(base.omega[i])}, {"companion_rpm", rad_s_to_rpm(comp.omega[i])}});
  }
  write_json(a.json, {{"command", "scale design"},
                      {"law", law_name(base.kind)},
                      {"scalars", scalars_json(base.kind, sc)},
                      {"defaulted", sol.defaulted},
                      {"base", design_json(base, src.origin)},
                      {"companion", design_json(comp, a.output)},
                      {"speeds", speeds},
                      {"power_ratio", fp},
                      {"velocity_ratio", fv},
                      {"time_ratio", ft},
                      {"window", jw},
                      {"warnings", warnings}});
  return 0;
}

// ---- check -----------------------------------------------------------------------------------

struct CheckArgs {
  std::string base, companion, base_gravity, companion_gravity, json;
  double tolerance = 0.01;
};

json check_json(const CheckResult& r, const Design& b, const Design& c) {
  json q = json::array();
  for (const auto& x : r.quantities) {
    q.push_back({{"key", x.key},
                 {"unit", shown_unit(x.unit)},
                 {"base", shown(x.unit, x.base)},
                 {"companion", shown(x.unit, x.actual)},
                 {"law_value", shown(x.unit, x.expected)},
                 {"deviation", x.deviation},
                 {"ok", x.ok}});
  }
  return {{"base", b.name},         {"companion", c.name},          {"law", law_name(b.kind)},
          {"valid", r.valid},       {"tolerance", r.tolerance},     {"scalars", scalars_json(b.kind, r.scalars)},
          {"quantities", q},        {"problems", r.problems},       {"notes", r.notes},
          {"warnings", r.warnings}, {"power_ratio", r.power_ratio}, {"velocity_ratio", r.velocity_ratio},
          {"target_rpm", rad_s_to_rpm(r.target_omega)}};
}

void print_check(const CheckResult& r, const Design& b, const Design& c) {
  int broken = 0;
  for (const auto& x : r.quantities) broken += x.ok ? 0 : 1;
  fmt::print("{} check {} -> {}: {}\n", law_name(b.kind), b.name, c.name,
             r.valid ? fmt::format("valid scaled pair (every quantity within {:g} %)", 100 * r.tolerance)
                     : fmt::format("NOT a valid scaled pair ({} {} the law at {:g} %{})", broken,
                                   broken == 1 ? "quantity breaks" : "quantities break", 100 * r.tolerance,
                                   r.problems.empty() ? "" : fmt::format(", {} shape problem(s)", r.problems.size())));
  fmt::print("scalars: {}\n", scalars_text(b.kind, r.scalars));
  std::vector<std::vector<std::string>> rows;
  for (const auto& x : r.quantities) {
    rows.push_back({x.key, shown_unit(x.unit), num(shown(x.unit, x.base)), num(shown(x.unit, x.actual)),
                    num(shown(x.unit, x.expected)), pct(x.deviation), x.ok ? "ok" : "BREAKS"});
  }
  print_table({"quantity", "unit", b.name, c.name, "law value", "deviation", ""}, rows);
  for (const auto& p : r.problems) fmt::print("problem: {}\n", p);
  for (const auto& n : r.notes) fmt::print("note: {}\n", n);
  fmt::print("predicted: power P'/P = {}, velocity V'/V = {}\n", num(r.power_ratio), num(r.velocity_ratio));
  print_warnings(r.warnings);
}

int run_check(const CheckArgs& a) {
  const auto bs = load(a.base, a.base_gravity);
  const auto cs = load(a.companion, a.companion_gravity);
  if (bs.size() != cs.size() && bs.size() != 1 && cs.size() != 1) {
    throw Error(fmt::format("scale check: {} has {} mass variants and {} has {}: they pair one to one, or one to many",
                            a.base, bs.size(), a.companion, cs.size()));
  }
  const std::size_t n = std::max(bs.size(), cs.size());
  json all = json::array();
  bool valid = true;
  for (std::size_t i = 0; i < n; ++i) {
    const Design& b = bs[bs.size() == 1 ? 0 : i].design;
    const Design& c = cs[cs.size() == 1 ? 0 : i].design;
    const CheckResult r = check_pair(b, c, a.tolerance);
    if (i > 0) fmt::print("\n");
    print_check(r, b, c);
    valid = valid && r.valid;
    all.push_back(check_json(r, b, c));
  }
  write_json(a.json, {{"command", "scale check"}, {"valid", valid}, {"pairs", all}});
  return valid ? 0 : 1;
}

// ---- predict and compare ---------------------------------------------------------------------

std::vector<scaling::Run> load_runs(const std::vector<std::string>& files) {
  std::vector<scaling::Run> all;
  for (const auto& f : files) {
    auto r = read_runs(f);
    all.insert(all.end(), r.begin(), r.end());
  }
  return all;
}

json fit_json(const LinearFit& f, const char* unit) {
  return {{"intercept", f.intercept}, {"slope_per_rad_s", f.slope}, {"r2", f.r2}, {"rmse", f.rmse}, {"n", f.n},
          {"rpm_min", rad_s_to_rpm(f.x_min)}, {"rpm_max", rad_s_to_rpm(f.x_max)}, {"unit", unit}};
}

void print_fits(const std::string& who, const FitSet& f) {
  const auto one = [&](const char* what, const LinearFit& l, const char* unit) {
    fmt::print("  {:<18} {:<8} n {:>2}  {} = {} + {} per rpm  R^2 {:.4f}  RMSE {} {}  speeds {}-{} rpm\n", who, what, l.n,
               what, num(l.intercept), num(rpm_to_rad_s(l.slope))  /* per rpm: d/d(rpm) = d/d(omega) x 2 pi / 60 */, l.r2, num(l.rmse), unit,
               num(rad_s_to_rpm(l.x_min)), num(rad_s_to_rpm(l.x_max)));
  };
  one("power", f.power, "W");
  if (f.velocity) one("velocity", *f.velocity, "m/s");
  else fmt::print("  {:<18} velocity: fewer than two runs give a velocity; not fitted\n", who);
}

struct PredictArgs {
  std::string base, companion, table_gravity, runs_name, json;
  std::vector<std::string> runs;
};

int run_predict(const PredictArgs& a, const Choices& ch) {
  const DesignSource src = load_one(a.base, a.table_gravity);
  const Design& base = src.design;
  Scalars sc;
  std::string comp_name;
  if (!a.companion.empty()) {
    if (ch.any()) throw Error("scale predict: give either a companion design or scalars/targets, not both");
    const DesignSource c = load_one(a.companion, a.table_gravity);
    const CheckResult r = check_pair(base, c.design);
    if (!r.valid) {
      std::fprintf(stderr, "helica: warning: %s -> %s is not a valid scaled pair (run `helica scale check`); "
                           "predicting with the inferred scalars\n",
                   base.name.c_str(), c.design.name.c_str());
    }
    sc = r.scalars;
    comp_name = c.design.name;
  } else {
    if (!ch.any()) throw Error("scale predict: give a companion design (--companion) or scalars/targets");
    sc = solve_scalars(base.kind, constraints_of(base, ch)).scalars;
    comp_name = base.name + "-companion";
  }
  const auto runs = runs_of(load_runs(a.runs), a.runs_name.empty() ? base.name : a.runs_name,
                            fmt::format("{}", fmt::join(a.runs, ", ")));
  std::vector<std::string> warnings = plausibility_warnings(base);
  for (auto& w : run_plausibility_warnings(runs)) warnings.push_back(std::move(w));
  print_warnings(warnings);
  fmt::print("{} prediction: {} -> {}  ({})\n", law_name(base.kind), base.name, comp_name, scalars_text(base.kind, sc));
  fmt::print("power P'/P = {}, velocity V'/V = {}\n", num(factor(sc, exponents::power)),
             num(factor(sc, exponents::velocity)));
  json groups = json::array();
  for (const auto& motor : motors_of(runs)) {
    const Prediction p = predict(base, sc, runs_of_motor(runs, motor));
    if (!motor.empty()) fmt::print("\nmotor {}:\n", motor);
    fmt::print("fits against speed (linear, evaluated at the exact speeds):\n");
    print_fits(base.name, p.base_fit);
    std::vector<std::vector<std::string>> rows;
    json jr = json::array();
    for (const auto& r : p.rows) {
      rows.push_back({num(rad_s_to_rpm(r.base_omega)), num(rad_s_to_rpm(r.target_omega)), num(r.base_power),
                      num(r.predicted_power), opt_num(r.base_velocity), opt_num(r.predicted_velocity),
                      r.base_extrapolated ? "extrapolated" : ""});
      jr.push_back({{"base_rpm", rad_s_to_rpm(r.base_omega)},
                    {"companion_rpm", rad_s_to_rpm(r.target_omega)},
                    {"base_power_W", r.base_power},
                    {"predicted_power_W", r.predicted_power},
                    {"base_velocity_m_s", opt_json(r.base_velocity)},
                    {"predicted_velocity_m_s", opt_json(r.predicted_velocity)},
                    {"base_extrapolated", r.base_extrapolated}});
    }
    print_table({"base rpm", "companion rpm", "base P (W)", "predicted P' (W)", "base V (m/s)", "predicted V' (m/s)",
                 ""},
                rows);
    json fits = {{"power", fit_json(p.base_fit.power, "W")}};
    if (p.base_fit.velocity) fits["velocity"] = fit_json(*p.base_fit.velocity, "m/s");
    groups.push_back({{"motor", motor}, {"base_fit", fits}, {"rows", jr}});
  }
  json out = {{"command", "scale predict"},
              {"law", law_name(base.kind)},
              {"base", base.name},
              {"companion", comp_name},
              {"scalars", scalars_json(base.kind, sc)},
              {"power_ratio", factor(sc, exponents::power)},
              {"velocity_ratio", factor(sc, exponents::velocity)},
              {"motors", groups}};
  if (groups.size() == 1) {
    out["base_fit"] = groups[0]["base_fit"];
    out["rows"] = groups[0]["rows"];
  }
  write_json(a.json, out);
  return 0;
}

struct CompareArgs {
  std::string base, companion, base_gravity, companion_gravity, base_runs_name, companion_runs_name, json, plot;
  std::vector<std::string> runs;
  double tolerance = 0.01;
};

int run_compare(const CompareArgs& a) {
  const DesignSource bsrc = load_one(a.base, a.base_gravity);
  const DesignSource csrc = load_one(a.companion, a.companion_gravity);
  const Design& b = bsrc.design;
  const Design& c = csrc.design;
  const CheckResult chk = check_pair(b, c, a.tolerance);
  if (!chk.valid) {
    std::fprintf(stderr, "helica: warning: %s -> %s is not a valid scaled pair (see `helica scale check`); comparing "
                         "with the inferred scalars\n",
                 b.name.c_str(), c.name.c_str());
  }
  const auto runs = load_runs(a.runs);
  const std::string src = fmt::format("{}", fmt::join(a.runs, ", "));
  const auto br = runs_of(runs, a.base_runs_name.empty() ? b.name : a.base_runs_name, src);
  const auto cr = runs_of(runs, a.companion_runs_name.empty() ? c.name : a.companion_runs_name, src);
  {
    std::vector<std::string> warnings = chk.warnings;  // the designs' plausibility, from the check
    for (const auto* set : {&br, &cr}) {
      for (auto& w : run_plausibility_warnings(*set)) warnings.push_back(std::move(w));
    }
    print_warnings(warnings);
  }
  const auto motors = motors_of(br);
  if (motors_of(cr) != motors) {
    throw Error(fmt::format("{}: the base runs have motors [{}] and the companion runs [{}]: they must match", src,
                            fmt::join(motors, ", "), fmt::join(motors_of(cr), ", ")));
  }
  fmt::print("{} comparison: {} -> {}  ({}{})\n", law_name(b.kind), b.name, c.name, scalars_text(b.kind, chk.scalars),
             chk.valid ? "" : "; pair breaks the law");
  fmt::print("predicted: power P'/P = {}, velocity V'/V = {}\n", num(factor(chk.scalars, exponents::power)),
             num(factor(chk.scalars, exponents::velocity)));
  std::vector<PlotPoint> pts;
  json groups = json::array();
  for (const auto& motor : motors) {
    // Motor by motor (leading and trailing motors of a rover load differently, SPEC S4).
    const Comparison cmp = compare(b, chk.scalars, runs_of_motor(br, motor), runs_of_motor(cr, motor));
    const Prediction& p = cmp.prediction;
    if (!motor.empty()) fmt::print("\nmotor {}:\n", motor);
    fmt::print("fits against speed (linear; base at its speeds, companion at the exact target speeds):\n");
    print_fits(b.name, p.base_fit);
    print_fits(c.name, cmp.companion_fit);
    std::vector<std::vector<std::string>> rows;
    json jr = json::array();
    for (const auto& r : cmp.rows) {
      const std::string label = fmt::format("{}{:.4g} rpm", motor.empty() ? "" : motor + ", ", rad_s_to_rpm(r.p.base_omega));
      rows.push_back({num(rad_s_to_rpm(r.p.base_omega)), num(rad_s_to_rpm(r.p.target_omega)), num(r.p.base_power),
                      num(r.actual_power), num(r.p.predicted_power), num(r.power_ratio), pct(r.power_error),
                      opt_num(r.actual_velocity), opt_num(r.p.predicted_velocity), opt_num(r.velocity_ratio),
                      pct(r.velocity_error),
                      (r.p.base_extrapolated || r.companion_extrapolated) ? "extrapolated" : ""});
      jr.push_back({{"base_rpm", rad_s_to_rpm(r.p.base_omega)},
                    {"companion_rpm", rad_s_to_rpm(r.p.target_omega)},
                    {"base_power_W", r.p.base_power},
                    {"companion_power_W", r.actual_power},
                    {"predicted_power_W", r.p.predicted_power},
                    {"power_ratio", r.power_ratio},
                    {"power_error", r.power_error},
                    {"base_velocity_m_s", opt_json(r.p.base_velocity)},
                    {"companion_velocity_m_s", opt_json(r.actual_velocity)},
                    {"predicted_velocity_m_s", opt_json(r.p.predicted_velocity)},
                    {"velocity_ratio", opt_json(r.velocity_ratio)},
                    {"velocity_error", opt_json(r.velocity_error)},
                    {"extrapolated", r.p.base_extrapolated || r.companion_extrapolated}});
      pts.push_back({"power", "W", label, r.p.predicted_power, r.actual_power});
      if (std::isfinite(r.actual_velocity)) {
        pts.push_back({"velocity", "m/s", label, r.p.predicted_velocity, r.actual_velocity});
      }
    }
    print_table({"base rpm", "target rpm", "P (W)", "P' (W)", "P' law (W)", "P'/P", "P error", "V' (m/s)",
                 "V' law (m/s)", "V'/V", "V error", ""},
                rows);
    fmt::print("mean |error|: power {}, velocity {}\n", pct(cmp.mean_abs_power_error), pct(cmp.mean_abs_velocity_error));
    json fits = {{"base_power", fit_json(p.base_fit.power, "W")},
                 {"companion_power", fit_json(cmp.companion_fit.power, "W")}};
    if (p.base_fit.velocity) fits["base_velocity"] = fit_json(*p.base_fit.velocity, "m/s");
    if (cmp.companion_fit.velocity) fits["companion_velocity"] = fit_json(*cmp.companion_fit.velocity, "m/s");
    groups.push_back({{"motor", motor},
                      {"fits", fits},
                      {"rows", jr},
                      {"mean_abs_power_error", cmp.mean_abs_power_error},
                      {"mean_abs_velocity_error", opt_json(cmp.mean_abs_velocity_error)}});
  }
  if (!a.plot.empty()) {
    write_comparison_plot(a.plot, pts,
                          fmt::format("{} {} -> {}: predicted by the law vs actual", law_name(b.kind), b.name, c.name));
    fmt::print("wrote {0}.png, {0}.svg (data {0}.csv)\n", a.plot);
  }
  json out = {{"command", "scale compare"},
              {"law", law_name(b.kind)},
              {"check", check_json(chk, b, c)},
              {"scalars", scalars_json(b.kind, chk.scalars)},
              {"power_ratio", factor(chk.scalars, exponents::power)},
              {"velocity_ratio", factor(chk.scalars, exponents::velocity)},
              {"motors", groups}};
  if (groups.size() == 1) {
    for (const char* k : {"fits", "rows", "mean_abs_power_error", "mean_abs_velocity_error"}) out[k] = groups[0][k];
  }
  write_json(a.json, out);
  return 0;
}

struct WindowArgs {
  std::string base, companion, base_series, companion_series, column = "power_W", base_gravity, companion_gravity, json;
  std::vector<double> window;
  double tolerance = 0.01;
};

int run_window(const WindowArgs& a) {
  const DesignSource bsrc = load_one(a.base, a.base_gravity);
  const DesignSource csrc = load_one(a.companion, a.companion_gravity);
  const Design& b = bsrc.design;
  const Design& c = csrc.design;
  const CheckResult chk = check_pair(b, c, a.tolerance);
  if (!chk.valid) {
    std::fprintf(stderr, "helica: warning: %s -> %s is not a valid scaled pair (see `helica scale check`)\n",
                 b.name.c_str(), c.name.c_str());
  }
  const WindowComparison w = compare_windows(b, c, chk.scalars, read_series(a.base_series, a.column),
                                             read_series(a.companion_series, a.column), a.column,
                                             {a.window.at(0), a.window.at(1)});
  fmt::print("{} window comparison of '{}': {} -> {}  ({})\n", law_name(b.kind), a.column, b.name, c.name,
             scalars_text(b.kind, chk.scalars));
  fmt::print("  same t sqrt(g/L) from {} to {}\n", num(dimensionless_time(b, w.base_window.t0)),
             num(dimensionless_time(b, w.base_window.t1)));
  print_table({"run", "window (s)", "mean"},
              {{b.name, fmt::format("{} - {}", num(w.base_window.t0), num(w.base_window.t1)), num(w.base_mean)},
               {c.name, fmt::format("{} - {}", num(w.companion_window.t0), num(w.companion_window.t1)),
                num(w.companion_mean)}});
  fmt::print("ratio {} / {} = {}; law {}; error {}\n", c.name, b.name, num(w.ratio), opt_num(w.predicted_ratio),
             pct(w.error));
  write_json(a.json, {{"command", "scale window"},
                      {"column", a.column},
                      {"scalars", scalars_json(b.kind, chk.scalars)},
                      {"base_window_s", {w.base_window.t0, w.base_window.t1}},
                      {"companion_window_s", {w.companion_window.t0, w.companion_window.t1}},
                      {"base_mean", w.base_mean},
                      {"companion_mean", w.companion_mean},
                      {"ratio", w.ratio},
                      {"predicted_ratio", opt_json(w.predicted_ratio)},
                      {"error", opt_json(w.error)}});
  return 0;
}

}  // namespace

void register_scale_commands(CLI::App& app, CommandSet& commands) {
  auto* scale = app.add_subcommand("scale", "granular scaling laws: GSL (wheels) and HGSL (screws), with gravity");
  scale->require_subcommand(1);
  const char* ref_help = "design: a config file (.toml) or TABLE.csv:NAME";
  {
    auto a = std::make_shared<DesignArgs>();
    auto ch = std::make_shared<Choices>();
    auto* sub = scale->add_subcommand("design", "design the companion of a base design from scalars or targets");
    sub->add_option("base", a->base, ref_help)->required();
    add_choice_options(sub, ch);
    sub->add_option("--name", a->name, "companion name (default: BASE-companion)");
    sub->add_option("-o,--output", a->output, "write the companion as a config file (TOML)")->check(non_empty_path());
    sub->add_option("--json", a->json, "write the design as JSON (- for stdout)");
    sub->add_option("--grousers", a->grousers, "grousers of a wheel from a table: none, straight or bihelix");
    sub->add_option("--table-gravity", a->table_gravity, "gravity of a table design (default earth)");
    sub->add_option("--window", a->window, "base averaging window T0 T1 (s): print the companion's window")->expected(2);
    commands.add(sub, [a, ch] { return run_design(*a, *ch); });
  }
  {
    auto a = std::make_shared<CheckArgs>();
    auto* sub = scale->add_subcommand("check", "check that two designs are a scaled pair; report what breaks the law");
    sub->add_option("base", a->base, ref_help)->required();
    sub->add_option("companion", a->companion, ref_help)->required();
    sub->add_option("--tolerance", a->tolerance, "relative tolerance per quantity (default 0.01)")
        ->check(CLI::Range(1e-9, 0.5));
    sub->add_option("--base-gravity", a->base_gravity, "gravity of a table base design (default earth)");
    sub->add_option("--companion-gravity", a->companion_gravity, "gravity of a table companion (default earth)");
    sub->add_option("--json", a->json, "write the result as JSON (- for stdout)");
    commands.add(sub, [a] { return run_check(*a); });
  }
  {
    auto a = std::make_shared<PredictArgs>();
    auto ch = std::make_shared<Choices>();
    auto* sub = scale->add_subcommand("predict", "predict a companion's power and velocity from runs of the base");
    sub->add_option("base", a->base, ref_help)->required();
    sub->add_option("--companion", a->companion, "companion design (scalars inferred), instead of scalars/targets");
    add_choice_options(sub, ch);
    sub->add_option("--runs", a->runs, "runs: CSV (design, rpm, power_W, velocity_m_s) or simulation summaries (.json); repeatable")->required()->check(CLI::ExistingFile);
    sub->add_option("--runs-name", a->runs_name, "name of the base in the runs file (default: its design name)");
    sub->add_option("--table-gravity", a->table_gravity, "gravity of table designs (default earth)");
    sub->add_option("--json", a->json, "write the prediction as JSON (- for stdout)");
    commands.add(sub, [a, ch] { return run_predict(*a, *ch); });
  }
  {
    auto a = std::make_shared<CompareArgs>();
    auto* sub = scale->add_subcommand("compare", "compare a companion's runs with the law's prediction from the base");
    sub->add_option("base", a->base, ref_help)->required();
    sub->add_option("companion", a->companion, ref_help)->required();
    sub->add_option("--runs", a->runs, "runs of both designs: CSV or simulation summaries (.json); repeatable")->required()->check(CLI::ExistingFile);
    sub->add_option("--base-runs-name", a->base_runs_name, "name of the base in the runs (default: design name)");
    sub->add_option("--companion-runs-name", a->companion_runs_name, "name of the companion in the runs");
    sub->add_option("--tolerance", a->tolerance, "tolerance of the pair check (default 0.01)")->check(CLI::Range(1e-9, 0.5));
    sub->add_option("--base-gravity", a->base_gravity, "gravity of a table base design (default earth)");
    sub->add_option("--companion-gravity", a->companion_gravity, "gravity of a table companion (default earth)");
    sub->add_option("--plot", a->plot, "write PREFIX.png and PREFIX.svg: predicted vs actual (needs matplotlib)");
    sub->add_option("--json", a->json, "write the comparison as JSON (- for stdout)");
    commands.add(sub, [a] { return run_compare(*a); });
  }
  {
    auto a = std::make_shared<WindowArgs>();
    auto* sub = scale->add_subcommand(
        "window", "compare two time series over the same dimensionless time window t sqrt(g/L)");
    sub->add_option("base", a->base, ref_help)->required();
    sub->add_option("companion", a->companion, ref_help)->required();
    sub->add_option("--base-series", a->base_series, "time-series CSV of the base run (time_s first)")
        ->required()->check(CLI::ExistingFile);
    sub->add_option("--companion-series", a->companion_series, "time-series CSV of the companion run")
        ->required()->check(CLI::ExistingFile);
    sub->add_option("--column", a->column, "column to average (default power_W)");
    sub->add_option("--window", a->window, "base window T0 T1 in s")->required()->expected(2);
    sub->add_option("--tolerance", a->tolerance, "tolerance of the pair check (default 0.01)")->check(CLI::Range(1e-9, 0.5));
    sub->add_option("--base-gravity", a->base_gravity, "gravity of a table base design (default earth)");
    sub->add_option("--companion-gravity", a->companion_gravity, "gravity of a table companion (default earth)");
    sub->add_option("--json", a->json, "write the result as JSON (- for stdout)");
    commands.add(sub, [a] { return run_window(*a); });
  }
}

}  // namespace helica::cli
