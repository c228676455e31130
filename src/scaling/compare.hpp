// Prediction of a companion's power and velocity from runs of a base design, and comparison with
// the companion's own runs, through linear fits against speed evaluated at the exact target speeds.
#pragma once

#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "scaling/design.hpp"
#include "scaling/tables.hpp"

namespace helica::scaling {

// y = intercept + slope * x by least squares, with the quality of the fit.
struct LinearFit {
  double intercept = 0.0;
  double slope = 0.0;
  double r2 = 1.0;     // coefficient of determination (1 when y is constant and fitted exactly)
  double rmse = 0.0;   // root-mean-square residual, in y's unit
  std::size_t n = 0;
  double x_min = 0.0, x_max = 0.0;
  double at(double x) const { return intercept + slope * x; }
  bool covers(double x) const;  // inside the measured range (with a 1e-9 relative margin)
};
// Throws helica::Error (naming `what`) with fewer than two distinct x values.
LinearFit fit_line(const std::vector<double>& x, const std::vector<double>& y, const std::string& what);

struct FitSet {
  LinearFit power;
  std::optional<LinearFit> velocity;  // absent when the runs give fewer than two velocities
};
FitSet fit_runs(const std::vector<Run>& runs, const std::string& what);

struct PredictionRow {
  double base_omega = 0.0;     // the base design's nominal speed, rad/s
  double target_omega = 0.0;   // the companion speed the law prescribes, rad/s
  double base_power = 0.0;     // base fit at base_omega
  double predicted_power = 0.0;
  double base_velocity = std::numeric_limits<double>::quiet_NaN();
  double predicted_velocity = std::numeric_limits<double>::quiet_NaN();
  bool base_extrapolated = false;  // base_omega outside the measured speeds
};
struct Prediction {
  Scalars scalars;
  double power_ratio = 1.0, velocity_ratio = 1.0;
  FitSet base_fit;
  std::vector<PredictionRow> rows;
};
// Speeds: the base design's speed list, or the measured speeds when the design lists none.
Prediction predict(const Design& base, const Scalars& scalars, const std::vector<Run>& base_runs);

struct ComparisonRow {
  PredictionRow p;
  double actual_power = 0.0;   // companion fit at target_omega
  double actual_velocity = std::numeric_limits<double>::quiet_NaN();
  double power_ratio = 0.0;    // actual_power / base_power
  double velocity_ratio = std::numeric_limits<double>::quiet_NaN();
  double power_error = 0.0;    // (actual - predicted) / predicted
  double velocity_error = std::numeric_limits<double>::quiet_NaN();
  bool companion_extrapolated = false;
};
struct Comparison {
  Prediction prediction;
  FitSet companion_fit;
  std::vector<ComparisonRow> rows;
  double mean_abs_power_error = 0.0;
  double mean_abs_velocity_error = std::numeric_limits<double>::quiet_NaN();
};
Comparison compare(const Design& base, const Scalars& scalars, const std::vector<Run>& base_runs,
                   const std::vector<Run>& companion_runs);

// Without fits, for runs at one or few speeds: each base speed's runs (means, when several)
// against the companion's runs at the speed the law prescribes, found within a relative
// `speed_tolerance`. Base speeds without such a companion run give no row; throws helica::Error
// when none has one. companion_fit stays empty; no row is extrapolated.
Comparison compare_matched(const Design& base, const Scalars& scalars, const std::vector<Run>& base_runs,
                           const std::vector<Run>& companion_runs, double speed_tolerance);

// Time window [t0, t1] of the companion that covers the same dimensionless time t sqrt(g/L) as
// the base window: t' = t sqrt(L'/g') / sqrt(L/g).
struct TimeWindow {
  double t0 = 0.0, t1 = 0.0;
};
TimeWindow companion_window(const Design& base, const Design& companion, const TimeWindow& base_window);
// Time average of y over [t0, t1] (trapezoids on the samples, linear interpolation at the ends).
// Throws helica::Error when the window is not inside the series.
double window_mean(const std::vector<double>& t, const std::vector<double>& y, const TimeWindow& w,
                   const std::string& what);

// One column of a time-series CSV (docs/outputs.md: '#' comments, header, first column time_s).
struct Series {
  std::vector<double> t, y;
};
Series read_series(const std::string& path, const std::string& column);
Series parse_series(const std::string& text, const std::string& path, const std::string& column);

// Means of one quantity over the same dimensionless time window in both runs, and what the law
// predicts for their ratio: columns named power_* scale as power, velocity_* as velocity;
// for any other column the predicted ratio is NaN.
struct WindowComparison {
  TimeWindow base_window, companion_window;
  double base_mean = 0.0, companion_mean = 0.0, ratio = 0.0;
  double predicted_ratio = std::numeric_limits<double>::quiet_NaN();
  double error = std::numeric_limits<double>::quiet_NaN();  // ratio / predicted - 1
};
WindowComparison compare_windows(const Design& base, const Design& companion, const Scalars& scalars,
                                 const Series& base_series, const Series& companion_series,
                                 const std::string& column, const TimeWindow& base_window);

}  // namespace helica::scaling
