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
  // Noise-scaled criterion (off when 0): at each window end the tolerance is raised to
  // noise_sigmas standard errors of the difference of the two window means, never above
  // max_tolerance. For coarse beds whose fluctuations alone move a window mean by more than
  // `tolerance`; the result says which tolerance was applied.
  double noise_sigmas = 0.0;
  double max_tolerance = 0.05;
};

struct SteadyResult {
  bool steady = false;
  double t_start = 0.0, t_end = 0.0;  // steady window (when not steady: the averaged span)
  double mean = 0.0, stddev = 0.0;    // over the last average_last_s of [t_start, t_end]
  std::size_t samples = 0;            // samples behind mean and stddev
  std::size_t first_sample = 0;       // index of the first of them (they run to the end)
  double average_from = 0.0;          // its time, so other series can be averaged alike
  std::string note;                   // what was averaged and why, in words
  // At the last window end: the tolerance applied (tolerance, or the noise-scaled one) and the
  // relative standard error of the window-mean difference (batch means; NaN when the record is
  // shorter than two windows or a batch is empty).
  double applied_tolerance = 0.0;
  double window_noise = 0.0;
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
// With noise_sigmas > 0 the tolerance in C(T) becomes
//   tol(T) = min(max_tolerance, max(tolerance, noise_sigmas * s(T) / max(|m(T - w)|, rms(y))))
// with s(T) = sqrt(s_cur^2 + s_prev^2), each window's standard error of the mean by batch
// means: the window cut into 5 equal-time batches, s = stddev(batch means) / sqrt(5). Batch
// means hold correlated samples together, which independent-sample errors would understate;
// they still read low when the noise's correlation time nears a batch (about 20 % low at
// w/20, 8 % at w/50), and with 4 degrees of freedom one window's estimate scatters by ~25 %.
// t must be strictly increasing; t and y finite and of equal size.
SteadyResult detect_steady(const std::vector<double>& t, const std::vector<double>& y,
                           const SteadyOptions& options = {});

// Least-squares slope of y against t over samples with t0 <= t <= t1 (e.g. velocity from
// position over the steady window). Optional outputs: the intercept at t = 0 and the
// coefficient of determination r2 (1 when y is constant). Needs two distinct times.
double linear_fit_slope(const std::vector<double>& t, const std::vector<double>& y, double t0,
                        double t1, double* intercept = nullptr, double* r2 = nullptr);

}  // namespace helica
