// Steady-state detection on time series (SPEC section 8) and the linear fit that turns
// position into velocity over the steady window.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

namespace helica {

struct SteadyOptions {
  double window_s = 1.0;        // length of the running mean window
  double tolerance = 0.01;      // allowed relative change between consecutive window means
  double average_last_s = 2.0;  // the reported mean covers this much of the steady window's end
};

struct SteadyResult {
  bool steady = false;
  double t_start = 0.0, t_end = 0.0;  // steady window (when not steady: the averaged span)
  double mean = 0.0, stddev = 0.0;    // over the last average_last_s of [t_start, t_end]
  std::size_t samples = 0;            // samples behind mean and stddev
  std::size_t first_sample = 0;       // index of the first of them (they run to the end)
  double average_from = 0.0;          // its time, so other series can be averaged alike
  std::string note;                   // what was averaged and why, in words
};

// For each sample time T with T - 2 w >= t.front() (w = window_s), compares the sample mean
// m(T) of y over (T - w, T] with the previous window's mean m(T - w) over (T - 2w, T - w]:
//   C(T):  |m(T) - m(T - w)| <= tolerance * max(|m(T - w)|, rms(y))
// where rms(y) is the root mean square of the whole record, a floor that keeps signals
// settling near zero from needing an ever-smaller absolute change. The steady window is
// [t_start, t.back()] with t_start the earliest window end T from which C holds at every
// later window end. mean and stddev (divisor n - 1) are over the samples in
// (t.back() - average_last_s, t.back()], or the whole steady window if that is shorter.
// steady = false when the record spans less than two windows or C fails at the last window
// end; mean and stddev then cover the record's last average_last_s, for information only.
// t must be strictly increasing; t and y finite and of equal size.
SteadyResult detect_steady(const std::vector<double>& t, const std::vector<double>& y,
                           const SteadyOptions& options = {});

// Least-squares slope of y against t over samples with t0 <= t <= t1 (e.g. velocity from
// position over the steady window). Optional outputs: the intercept at t = 0 and the
// coefficient of determination r2 (1 when y is constant). Needs two distinct times.
double linear_fit_slope(const std::vector<double>& t, const std::vector<double>& y, double t0,
                        double t1, double* intercept = nullptr, double* r2 = nullptr);

}  // namespace helica
