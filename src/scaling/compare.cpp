#include "scaling/compare.hpp"

#include <algorithm>
#include <cmath>
#include <set>

#include <fmt/format.h>
#include <fstream>
#include <sstream>

#include "core/error.hpp"

namespace helica::scaling {

bool LinearFit::covers(double x) const {
  const double m = 1e-9 * std::max(std::abs(x_min), std::abs(x_max));
  return x >= x_min - m && x <= x_max + m;
}

LinearFit fit_line(const std::vector<double>& x, const std::vector<double>& y, const std::string& what) {
  if (x.size() != y.size()) throw Error(fmt::format("{}: {} speeds but {} values", what, x.size(), y.size()));
  std::set<double> distinct(x.begin(), x.end());
  if (distinct.size() < 2) {
    throw Error(fmt::format("{}: a fit against speed needs runs at two or more different speeds, got {} run(s) at {} "
                            "speed(s)",
                            what, x.size(), distinct.size()));
  }
  const double n = static_cast<double>(x.size());
  double mx = 0, my = 0;
  for (std::size_t i = 0; i < x.size(); ++i) {
    mx += x[i];
    my += y[i];
  }
  mx /= n;
  my /= n;
  double sxx = 0, sxy = 0, syy = 0;
  for (std::size_t i = 0; i < x.size(); ++i) {
    sxx += (x[i] - mx) * (x[i] - mx);
    sxy += (x[i] - mx) * (y[i] - my);
    syy += (y[i] - my) * (y[i] - my);
  }
  LinearFit f;
  f.slope = sxy / sxx;
  f.intercept = my - f.slope * mx;
  double ss = 0;
  for (std::size_t i = 0; i < x.size(); ++i) {
    const double r = y[i] - f.at(x[i]);
    ss += r * r;
  }
  f.rmse = std::sqrt(ss / n);
  f.r2 = syy > 0 ? 1.0 - ss / syy : 1.0;
  f.n = x.size();
  f.x_min = *distinct.begin();
  f.x_max = *distinct.rbegin();
  return f;
}

FitSet fit_runs(const std::vector<Run>& runs, const std::string& what) {
  std::vector<double> w, p, wv, v;
  for (const auto& r : runs) {
    w.push_back(r.omega);
    p.push_back(r.power);
    if (std::isfinite(r.velocity)) {
      wv.push_back(r.omega);
      v.push_back(r.velocity);
    }
  }
  FitSet f;
  f.power = fit_line(w, p, what + " power");
  if (std::set<double>(wv.begin(), wv.end()).size() >= 2) f.velocity = fit_line(wv, v, what + " velocity");
  return f;
}

Prediction predict(const Design& base, const Scalars& sc, const std::vector<Run>& base_runs) {
  validate(sc, base.kind);
  Prediction out;
  out.scalars = sc;
  out.power_ratio = factor(sc, exponents::power);
  out.velocity_ratio = factor(sc, exponents::velocity);
  out.base_fit = fit_runs(base_runs, fmt::format("runs of '{}'", base.name));
  std::vector<double> speeds = base.omega;
  if (speeds.empty()) {
    std::set<double> s;
    for (const auto& r : base_runs) s.insert(r.omega);
    speeds.assign(s.begin(), s.end());
  }
  const double k = factor(sc, exponents::speed);
  for (double w : speeds) {
    PredictionRow row;
    row.base_omega = w;
    row.target_omega = w * k;
    row.base_power = out.base_fit.power.at(w);
    row.predicted_power = row.base_power * out.power_ratio;
    row.base_extrapolated = !out.base_fit.power.covers(w);
    if (out.base_fit.velocity) {
      row.base_velocity = out.base_fit.velocity->at(w);
      row.predicted_velocity = row.base_velocity * out.velocity_ratio;
      row.base_extrapolated = row.base_extrapolated || !out.base_fit.velocity->covers(w);
    }
    out.rows.push_back(row);
  }
  return out;
}

Comparison compare(const Design& base, const Scalars& sc, const std::vector<Run>& base_runs,
                   const std::vector<Run>& companion_runs) {
  Comparison out;
  out.prediction = predict(base, sc, base_runs);
  out.companion_fit = fit_runs(companion_runs, "companion runs");
  double sp = 0, sv = 0;
  int nv = 0;
  for (const auto& p : out.prediction.rows) {
    ComparisonRow row;
    row.p = p;
    row.actual_power = out.companion_fit.power.at(p.target_omega);
    row.power_ratio = row.actual_power / p.base_power;
    row.power_error = (row.actual_power - p.predicted_power) / p.predicted_power;
    row.companion_extrapolated = !out.companion_fit.power.covers(p.target_omega);
    sp += std::abs(row.power_error);
    if (out.companion_fit.velocity && std::isfinite(p.predicted_velocity)) {
      row.actual_velocity = out.companion_fit.velocity->at(p.target_omega);
      row.velocity_ratio = row.actual_velocity / p.base_velocity;
      row.velocity_error = (row.actual_velocity - p.predicted_velocity) / p.predicted_velocity;
      row.companion_extrapolated = row.companion_extrapolated || !out.companion_fit.velocity->covers(p.target_omega);
      sv += std::abs(row.velocity_error);
      ++nv;
    }
    out.rows.push_back(row);
  }
  out.mean_abs_power_error = out.rows.empty() ? 0.0 : sp / static_cast<double>(out.rows.size());
  if (nv > 0) out.mean_abs_velocity_error = sv / nv;
  return out;
}

namespace {

struct SpeedMean {
  double omega = 0.0, power = 0.0, velocity = 0.0;
  int velocities = 0;
};

// Runs grouped by speed (exact), with the mean power and the mean of the finite velocities.
std::vector<SpeedMean> speed_means(const std::vector<Run>& runs) {
  std::vector<SpeedMean> out;
  std::vector<int> counts;
  for (const Run& r : runs) {
    auto it = std::find_if(out.begin(), out.end(), [&](const SpeedMean& m) { return m.omega == r.omega; });
    if (it == out.end()) {
      out.push_back({r.omega, 0.0, 0.0, 0});
      counts.push_back(0);
      it = out.end() - 1;
    }
    it->power += r.power;
    ++counts[static_cast<std::size_t>(it - out.begin())];
    if (std::isfinite(r.velocity)) {
      it->velocity += r.velocity;
      ++it->velocities;
    }
  }
  for (std::size_t i = 0; i < out.size(); ++i) {
    out[i].power /= counts[i];
    out[i].velocity = out[i].velocities > 0 ? out[i].velocity / out[i].velocities : std::nan("");
  }
  std::sort(out.begin(), out.end(), [](const SpeedMean& a, const SpeedMean& b) { return a.omega < b.omega; });
  return out;
}

}  // namespace

Comparison compare_matched(const Design& base, const Scalars& sc, const std::vector<Run>& base_runs,
                           const std::vector<Run>& companion_runs, double speed_tolerance) {
  validate(sc, base.kind);
  Comparison out;
  out.prediction.scalars = sc;
  out.prediction.power_ratio = factor(sc, exponents::power);
  out.prediction.velocity_ratio = factor(sc, exponents::velocity);
  const double k = factor(sc, exponents::speed);
  const std::vector<SpeedMean> companions = speed_means(companion_runs);
  double sp = 0, sv = 0;
  int nv = 0;
  for (const SpeedMean& b : speed_means(base_runs)) {
    const double target = b.omega * k;
    const SpeedMean* match = nullptr;
    for (const SpeedMean& c : companions) {
      const double off = std::abs(c.omega - target);
      if (off <= speed_tolerance * std::abs(target) && (!match || off < std::abs(match->omega - target))) match = &c;
    }
    if (!match) continue;
    ComparisonRow row;
    row.p.base_omega = b.omega;
    row.p.target_omega = target;
    row.p.base_power = b.power;
    row.p.predicted_power = b.power * out.prediction.power_ratio;
    row.actual_power = match->power;
    row.power_ratio = row.actual_power / b.power;
    row.power_error = (row.actual_power - row.p.predicted_power) / row.p.predicted_power;
    sp += std::abs(row.power_error);
    if (std::isfinite(b.velocity) && std::isfinite(match->velocity)) {
      row.p.base_velocity = b.velocity;
      row.p.predicted_velocity = b.velocity * out.prediction.velocity_ratio;
      row.actual_velocity = match->velocity;
      row.velocity_ratio = row.actual_velocity / b.velocity;
      row.velocity_error = (row.actual_velocity - row.p.predicted_velocity) / row.p.predicted_velocity;
      sv += std::abs(row.velocity_error);
      ++nv;
    }
    out.prediction.rows.push_back(row.p);
    out.rows.push_back(row);
  }
  if (out.rows.empty()) {
    throw Error(fmt::format("no companion run within {:g} % of the speed the law prescribes for any run of '{}'",
                            100 * speed_tolerance, base.name));
  }
  out.mean_abs_power_error = sp / static_cast<double>(out.rows.size());
  if (nv > 0) out.mean_abs_velocity_error = sv / nv;
  return out;
}

TimeWindow companion_window(const Design& base, const Design& comp, const TimeWindow& w) {
  if (!(w.t1 > w.t0) || !(w.t0 >= 0.0)) {
    throw Error(fmt::format("time window: need 0 <= t0 < t1, got [{}, {}] s", w.t0, w.t1));
  }
  const double k = std::sqrt(characteristic_length(comp) / comp.gravity) /
                   std::sqrt(characteristic_length(base) / base.gravity);
  return {w.t0 * k, w.t1 * k};
}

double window_mean(const std::vector<double>& t, const std::vector<double>& y, const TimeWindow& w,
                   const std::string& what) {
  if (t.size() != y.size() || t.size() < 2) throw Error(fmt::format("{}: need at least two samples", what));
  for (std::size_t i = 1; i < t.size(); ++i) {
    if (!(t[i] > t[i - 1])) throw Error(fmt::format("{}: times must increase (sample {})", what, i + 1));
  }
  if (!(w.t1 > w.t0) || w.t0 < t.front() || w.t1 > t.back()) {
    throw Error(fmt::format("{}: window [{:g}, {:g}] s is not inside the series [{:g}, {:g}] s", what, w.t0, w.t1,
                            t.front(), t.back()));
  }
  const auto value_at = [&](double x) {
    auto it = std::upper_bound(t.begin(), t.end(), x);
    if (it == t.end()) return y.back();
    const std::size_t j = static_cast<std::size_t>(it - t.begin());
    if (j == 0) return y.front();
    const double f = (x - t[j - 1]) / (t[j] - t[j - 1]);
    return y[j - 1] + f * (y[j] - y[j - 1]);
  };
  double area = 0.0;
  double xa = w.t0, ya = value_at(w.t0);
  for (std::size_t i = 0; i < t.size(); ++i) {
    if (t[i] <= w.t0) continue;
    if (t[i] >= w.t1) break;
    area += 0.5 * (ya + y[i]) * (t[i] - xa);
    xa = t[i];
    ya = y[i];
  }
  area += 0.5 * (ya + value_at(w.t1)) * (w.t1 - xa);
  return area / (w.t1 - w.t0);
}

Series parse_series(const std::string& text, const std::string& path, const std::string& column) {
  const CsvFile f = parse_csv(text, path);
  const int ct = f.require_column("time_s");
  const int cy = f.require_column(column);
  Series s;
  for (const auto& row : f.rows) {
    const std::string where = fmt::format("{}:{}", path, row.line);
    const auto parse = [&](int c) {
      const std::string& cell = row.cells[c];
      char* end = nullptr;
      const double v = std::strtod(cell.c_str(), &end);
      if (cell.empty() || end != cell.c_str() + cell.size() || !std::isfinite(v)) {
        throw Error(fmt::format("{}: column '{}': '{}' is not a finite number", where, f.header[c], cell));
      }
      return v;
    };
    s.t.push_back(parse(ct));
    s.y.push_back(parse(cy));
  }
  return s;
}

Series read_series(const std::string& path, const std::string& column) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw IoError(fmt::format("{}: cannot open file", path));
  std::stringstream ss;
  ss << in.rdbuf();
  return parse_series(ss.str(), path, column);
}

WindowComparison compare_windows(const Design& base, const Design& comp, const Scalars& sc, const Series& bs,
                                 const Series& cs, const std::string& column, const TimeWindow& w) {
  WindowComparison out;
  out.base_window = w;
  out.companion_window = companion_window(base, comp, w);
  out.base_mean = window_mean(bs.t, bs.y, out.base_window, fmt::format("base series '{}'", column));
  out.companion_mean = window_mean(cs.t, cs.y, out.companion_window, fmt::format("companion series '{}'", column));
  out.ratio = out.companion_mean / out.base_mean;
  if (column.rfind("power", 0) == 0) out.predicted_ratio = factor(sc, exponents::power);
  if (column.rfind("velocity", 0) == 0) out.predicted_ratio = factor(sc, exponents::velocity);
  if (std::isfinite(out.predicted_ratio)) out.error = out.ratio / out.predicted_ratio - 1.0;
  return out;
}

}  // namespace helica::scaling
