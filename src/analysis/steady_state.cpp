#include "analysis/steady_state.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include <fmt/format.h>

#include "core/error.hpp"

namespace helica {
namespace {

void check_series(const char* what, const std::vector<double>& t, const std::vector<double>& y) {
  if (t.size() != y.size())
    throw Error(fmt::format("{}: {} times but {} values", what, t.size(), y.size()));
  for (std::size_t i = 0; i < t.size(); ++i) {
    if (!std::isfinite(t[i]) || !std::isfinite(y[i]))
      throw Error(fmt::format("{}: sample {} is not finite (t = {}, y = {})", what, i, t[i], y[i]));
    if (i > 0 && !(t[i] > t[i - 1]))
      throw Error(fmt::format("{}: times must increase strictly, but t[{}] = {} follows t[{}] = {}",
                              what, i, t[i], i - 1, t[i - 1]));
  }
}

struct Stats {
  double mean = std::numeric_limits<double>::quiet_NaN();
  double stddev = std::numeric_limits<double>::quiet_NaN();
  std::size_t n = 0;
};

// Two-pass mean and sample standard deviation of y[first, last).
Stats stats(const std::vector<double>& y, std::size_t first, std::size_t last) {
  Stats s;
  s.n = last > first ? last - first : 0;
  if (s.n == 0) return s;
  double sum = 0.0;
  for (std::size_t i = first; i < last; ++i) sum += y[i];
  s.mean = sum / static_cast<double>(s.n);
  double ss = 0.0;
  for (std::size_t i = first; i < last; ++i) ss += (y[i] - s.mean) * (y[i] - s.mean);
  s.stddev = s.n > 1 ? std::sqrt(ss / static_cast<double>(s.n - 1)) : 0.0;
  return s;
}

// First index whose time exceeds `limit` (times sorted).
std::size_t first_after(const std::vector<double>& t, double limit) {
  return static_cast<std::size_t>(std::upper_bound(t.begin(), t.end(), limit) - t.begin());
}

}  // namespace

SteadyResult detect_steady(const std::vector<double>& t, const std::vector<double>& y,
                           const SteadyOptions& o) {
  check_series("steady-state detection", t, y);
  if (!(o.window_s > 0.0) || !std::isfinite(o.window_s))
    throw Error(fmt::format("steady-state detection: window_s = {} must be positive", o.window_s));
  if (!(o.tolerance > 0.0) || !std::isfinite(o.tolerance))
    throw Error(fmt::format("steady-state detection: tolerance = {} must be positive", o.tolerance));
  if (!(o.average_last_s > 0.0) || !std::isfinite(o.average_last_s))
    throw Error(fmt::format("steady-state detection: average_last_s = {} must be positive",
                            o.average_last_s));
  const bool noise_scaled = o.noise_sigmas > 0.0;
  if (!(o.noise_sigmas >= 0.0) || !std::isfinite(o.noise_sigmas))
    throw Error(fmt::format("steady-state detection: noise_sigmas = {} must be >= 0", o.noise_sigmas));
  if (noise_scaled && (!(o.max_tolerance >= o.tolerance) || !std::isfinite(o.max_tolerance)))
    throw Error(fmt::format("steady-state detection: max_tolerance = {} must be at least the tolerance {}",
                            o.max_tolerance, o.tolerance));

  SteadyResult r;
  r.applied_tolerance = o.tolerance;
  r.window_noise = std::numeric_limits<double>::quiet_NaN();
  const std::size_t n = t.size();
  if (n == 0) {
    r.mean = r.stddev = std::numeric_limits<double>::quiet_NaN();
    r.note = "not steady: the record is empty";
    return r;
  }
  const double w = o.window_s;
  // Window edges are computed in floating point; this slack keeps a sample that sits exactly
  // on an edge on the same side for every window, far below any sampling interval.
  const double eps = 1e-9 * (std::abs(t.back()) + w);

  // Averages the last average_last_s of [t_lo, t.back()], or all of it when shorter.
  auto average_tail = [&](double t_lo, const char* what) {
    const double span = t.back() - t_lo;
    std::size_t first = 0;
    if (span >= o.average_last_s) {
      first = first_after(t, t.back() - o.average_last_s + eps);
      r.t_start = t.back() - o.average_last_s;
      r.note += fmt::format("; mean over the last {:g} s", o.average_last_s);
    } else {
      first = first_after(t, t_lo - eps);
      r.t_start = t_lo;
      r.note += fmt::format("; {} ({:g} s) is shorter than average_last_s = {:g} s, mean over all "
                            "of it",
                            what, span, o.average_last_s);
    }
    if (!r.steady) r.note += " (for information only)";
    r.t_end = t.back();
    const Stats s = stats(y, first, n);
    r.first_sample = first;
    r.average_from = first < n ? t[first] : t.back();
    r.mean = s.mean;
    r.stddev = s.stddev;
    r.samples = s.n;
  };

  if (t.back() - t.front() < 2.0 * w - eps) {
    r.note = fmt::format("not steady: the record spans {:g} s, less than two windows of {:g} s",
                         t.back() - t.front(), w);
    average_tail(t.front(), "the record");
    return r;
  }

  double sum_sq = 0.0;
  for (double v : y) sum_sq += v * v;
  const double rms = std::sqrt(sum_sq / static_cast<double>(n));

  // Prefix sums about the record mean keep the window sums accurate for large offsets.
  double ref = 0.0;
  for (double v : y) ref += v;
  ref /= static_cast<double>(n);
  std::vector<long double> prefix(n + 1, 0.0L);
  for (std::size_t i = 0; i < n; ++i) prefix[i + 1] = prefix[i] + (y[i] - ref);
  auto window_mean = [&](std::size_t a, std::size_t b) {  // samples [a, b)
    return ref + static_cast<double>((prefix[b] - prefix[a]) / static_cast<long double>(b - a));
  };

  // Standard error of the mean of y over (lo, hi] by batch means; NaN if a batch is empty.
  constexpr int kBatches = 5;
  auto batch_error = [&](double lo, double hi) {
    double m[kBatches];
    std::size_t from = first_after(t, lo + eps);
    for (int j = 0; j < kBatches; ++j) {
      const std::size_t to = first_after(t, lo + (hi - lo) * (j + 1) / kBatches + eps);
      if (to <= from) return std::numeric_limits<double>::quiet_NaN();
      m[j] = window_mean(from, to);
      from = to;
    }
    double mean = 0.0;
    for (double v : m) mean += v / kBatches;
    double ss = 0.0;
    for (double v : m) ss += (v - mean) * (v - mean);
    return std::sqrt(ss / (kBatches - 1) / kBatches);
  };

  bool holding = false;
  double start = 0.0, last_change = 0.0, last_time = 0.0, last_tolerance = o.tolerance;
  double last_noise = std::numeric_limits<double>::quiet_NaN();
  std::size_t a = 0, b = 0;  // current window [a, k], previous window [b, a)
  for (std::size_t k = 0; k < n; ++k) {
    const double T = t[k];
    if (T - 2.0 * w < t.front() - eps) continue;
    while (a < n && t[a] <= T - w + eps) ++a;
    while (b < n && t[b] <= T - 2.0 * w + eps) ++b;
    if (a > k || b >= a) {
      r.note = fmt::format("not steady: sampling interval near t = {:g} s is longer than the "
                           "window of {:g} s",
                           T, w);
      average_tail(t.front(), "the record");
      return r;
    }
    const double m = window_mean(a, k + 1);
    const double m_prev = window_mean(b, a);
    const double scale = std::max(std::abs(m_prev), rms);
    const double change = scale > 0.0 ? std::abs(m - m_prev) / scale : 0.0;
    double tolerance = o.tolerance;
    double noise = std::numeric_limits<double>::quiet_NaN();
    if (noise_scaled && scale > 0.0) {
      const double s_cur = batch_error(T - w, T), s_prev = batch_error(T - 2.0 * w, T - w);
      noise = std::sqrt(s_cur * s_cur + s_prev * s_prev) / scale;
      if (std::isfinite(noise)) tolerance = std::min(o.max_tolerance, std::max(o.tolerance, o.noise_sigmas * noise));
    }
    const bool ok = change <= tolerance;
    if (ok && !holding) start = T;
    holding = ok;
    last_change = change;
    last_time = T;
    last_tolerance = tolerance;
    last_noise = noise;
  }
  r.applied_tolerance = last_tolerance;
  r.window_noise = last_noise;
  // How the tolerance was set, for the notes.
  auto tolerance_words = [&]() {
    if (!noise_scaled) return fmt::format("{:.3g}%", 100.0 * o.tolerance);
    if (!std::isfinite(last_noise))
      return fmt::format("{:.3g}% (noise-scaled, but a batch of the window is empty: fixed tolerance)",
                         100.0 * o.tolerance);
    return fmt::format("{:.3g}% = max({:.3g}%, {:g} x the window means' noise {:.3g}%), capped at {:.3g}%; "
                       "noise-scaled, not the fixed criterion",
                       100.0 * last_tolerance, 100.0 * o.tolerance, o.noise_sigmas, 100.0 * last_noise,
                       100.0 * o.max_tolerance);
  };

  if (!holding) {
    r.note = fmt::format("not steady: at the end of the record (t = {:g} s) the {:g} s window "
                         "mean changed by {:.3g}% of max(|previous mean|, record rms), more than "
                         "the tolerance of {}",
                         last_time, w, 100.0 * last_change, tolerance_words());
    // Tell a signal still drifting apart from one whose noise swamps the test.
    const std::size_t a_end = first_after(t, t.back() - w + eps);
    const std::size_t b_end = first_after(t, t.back() - 2.0 * w + eps);
    const Stats cur = stats(y, a_end, n), prev = stats(y, b_end, a_end);
    const double se = std::sqrt(cur.stddev * cur.stddev / static_cast<double>(cur.n) +
                                prev.stddev * prev.stddev / static_cast<double>(prev.n));
    const double scale = std::max(std::abs(prev.mean), rms);
    if (!noise_scaled && scale > 0.0 && 2.0 * se / scale > o.tolerance)
      r.note += fmt::format(" (sample noise alone moves a window mean by about {:.3g}%, treating "
                            "samples as independent: lengthen the window or loosen the "
                            "tolerance)",
                            100.0 * se / scale);
    average_tail(t.front(), "the record");
    return r;
  }

  r.steady = true;
  r.note = fmt::format("steady from t = {:g} s (window {:g} s, tolerance {})", start, w, tolerance_words());
  average_tail(start, "the steady window");
  // average_tail sets t_start to the averaged span; the steady window itself starts earlier.
  r.t_start = start;
  return r;
}

double linear_fit_slope(const std::vector<double>& t, const std::vector<double>& y, double t0,
                        double t1, double* intercept, double* r2) {
  check_series("linear fit", t, y);
  if (!(t1 >= t0))
    throw Error(fmt::format("linear fit: interval [{}, {}] is empty or not a number", t0, t1));
  const double eps = 1e-9 * (std::abs(t0) + std::abs(t1) + (t1 - t0));
  const std::size_t first = static_cast<std::size_t>(
      std::lower_bound(t.begin(), t.end(), t0 - eps) - t.begin());
  const std::size_t last = first_after(t, t1 + eps);
  const std::size_t m = last > first ? last - first : 0;
  if (m < 2)
    throw Error(fmt::format("linear fit: only {} sample(s) in [{}, {}]; at least two are needed",
                            m, t0, t1));
  // Centred sums: the raw normal equations lose digits when t is far from zero.
  double tm = 0.0, ym = 0.0;
  for (std::size_t i = first; i < last; ++i) {
    tm += t[i];
    ym += y[i];
  }
  tm /= static_cast<double>(m);
  ym /= static_cast<double>(m);
  double stt = 0.0, sty = 0.0, syy = 0.0;
  for (std::size_t i = first; i < last; ++i) {
    const double dt = t[i] - tm, dy = y[i] - ym;
    stt += dt * dt;
    sty += dt * dy;
    syy += dy * dy;
  }
  const double slope = sty / stt;
  if (intercept) *intercept = ym - slope * tm;
  if (r2) {
    double ss_res = 0.0;
    for (std::size_t i = first; i < last; ++i) {
      const double e = y[i] - (ym + slope * (t[i] - tm));
      ss_res += e * e;
    }
    *r2 = syy > 0.0 ? 1.0 - ss_res / syy : 1.0;
  }
  return slope;
}

}  // namespace helica
