#include "analysis/steady_state.hpp"
#include "analysis/steady_json.hpp"

#include <algorithm>
#include <cmath>
#include <functional>
#include <random>

#include <gtest/gtest.h>

#include "core/error.hpp"

namespace helica {
namespace {

struct Series {
  std::vector<double> t, y;
};

Series sample(double t_end, double dt, const std::function<double(double)>& f) {
  Series s;
  const auto n = static_cast<std::size_t>(std::llround(t_end / dt));
  for (std::size_t i = 0; i <= n; ++i) {
    const double t = static_cast<double>(i) * dt;
    s.t.push_back(t);
    s.y.push_back(f(t));
  }
  return s;
}

double rms(const std::vector<double>& y) {
  double s = 0.0;
  for (double v : y) s += v * v;
  return std::sqrt(s / static_cast<double>(y.size()));
}

// Earliest T where g(T) <= 0, for g decreasing through zero on [lo, hi].
double bisect(const std::function<double(double)>& g, double lo, double hi) {
  for (int i = 0; i < 200; ++i) {
    const double mid = 0.5 * (lo + hi);
    (g(mid) <= 0.0 ? hi : lo) = mid;
  }
  return hi;
}

// y = A (1 - exp(-t / tau)). Its mean over (T - w, T] is
//   m(T) = A - A (tau / w) (exp(w / tau) - 1) exp(-T / tau),
// so |m(T) - m(T - w)| = A (tau / w) (exp(w / tau) - 1)^2 exp(-T / tau) falls monotonically
// and the detector must switch on where it first drops to tolerance * m(T - w) (m(T - w)
// exceeds the record's rms here, so the floor is inactive).
TEST(SteadyState, FirstOrderStepSettlesWhenPredicted) {
  const double A = 2.0, tau = 0.5, w = 1.0, tol = 0.01;
  const Series s = sample(10.0, 1e-3, [&](double t) { return A * (1.0 - std::exp(-t / tau)); });
  auto m = [&](double T) { return A - A * (tau / w) * (std::exp(w / tau) - 1.0) * std::exp(-T / tau); };
  const double predicted = bisect([&](double T) { return (m(T) - m(T - w)) - tol * m(T - w); },
                                  2.0, 10.0);
  ASSERT_GT(m(predicted - w), rms(s.y));
  const SteadyResult r = detect_steady(s.t, s.y, {w, tol, 2.0});
  ASSERT_TRUE(r.steady) << r.note;
  // Hand value: 20.41 exp(-2 T) = 0.01 m(T - 1) gives T close to 3.81 s.
  EXPECT_NEAR(predicted, 3.81, 0.01);
  // Sample means differ from the integrals by O(dt); a few samples of slack, far below w.
  EXPECT_NEAR(r.t_start, predicted, 5e-3);
  EXPECT_DOUBLE_EQ(r.t_end, 10.0);
  // Mean over (8, 10]: A - A tau / 2 (exp(-16) - exp(-20)) / 1, i.e. A to within 1e-7.
  EXPECT_NEAR(r.mean, A - A * tau / 2.0 * (std::exp(-16.0) - std::exp(-20.0)), 1e-6);
  EXPECT_LT(r.stddev, 1e-6);
  EXPECT_EQ(r.samples, 2000u);
  // The first averaged sample is the one just after t = 8 s (samples at k ms).
  EXPECT_EQ(r.first_sample, s.t.size() - r.samples);
  EXPECT_NEAR(r.average_from, 8.001, 1e-9);
}

TEST(SteadyState, ShortSteadyWindowIsAveragedWholeAndSaysSo) {
  const double A = 2.0, tau = 0.5;
  const Series s = sample(5.0, 1e-3, [&](double t) { return A * (1.0 - std::exp(-t / tau)); });
  const SteadyResult r = detect_steady(s.t, s.y, {});
  ASSERT_TRUE(r.steady) << r.note;
  EXPECT_NEAR(r.t_start, 3.81, 0.01);
  EXPECT_NE(r.note.find("shorter than average_last_s"), std::string::npos) << r.note;
  EXPECT_NEAR(static_cast<double>(r.samples), (5.0 - r.t_start) / 1e-3 + 1.0, 1.0);
}

TEST(SteadyState, NoisyConstantIsSteadyFromTheFirstComparison) {
  std::mt19937_64 rng(12345);
  std::normal_distribution<double> noise(0.0, 0.1);
  // 2 % noise and 1000 samples per window: consecutive window means differ by about 0.09 %
  // (one sigma), so the 1 % test has an eleven-sigma margin.
  const Series s = sample(10.0, 1e-3, [&](double) { return 5.0 + noise(rng); });
  const SteadyResult r = detect_steady(s.t, s.y, {});
  ASSERT_TRUE(r.steady) << r.note;
  EXPECT_NEAR(r.t_start, 2.0, 1e-9);
  EXPECT_EQ(r.samples, 2000u);
  EXPECT_NEAR(r.mean, 5.0, 4.0 * 0.1 / std::sqrt(2000.0));
  EXPECT_NEAR(r.stddev, 0.1, 0.01);
}

TEST(SteadyState, RampIsFlaggedAsNeverSteady) {
  // y = 1 + t: each window mean exceeds the previous by w = 1, i.e. by 1/(T - 0.5) of it,
  // still 5 % at T = 20 s.
  const Series s = sample(20.0, 1e-2, [](double t) { return 1.0 + t; });
  const SteadyResult r = detect_steady(s.t, s.y, {});
  EXPECT_FALSE(r.steady);
  EXPECT_NE(r.note.find("not steady"), std::string::npos) << r.note;
  EXPECT_NE(r.note.find("5.13%"), std::string::npos) << r.note;  // 1 / 19.5
  // Mean over (18, 20] is reported for information: 1 + 19.005 with 200 samples.
  EXPECT_EQ(r.samples, 200u);
  EXPECT_NEAR(r.mean, 20.005, 1e-9);
}

// y = exp(-t / tau) decays to zero, so consecutive window means keep the same ratio
// exp(-w / tau) and a purely relative test never passes. With the rms floor the test is
// (tau / w) (exp(w / tau) - 1)^2 exp(-T / tau) <= tolerance * rms once m(T - w) < rms.
TEST(SteadyState, SignalSettlingToZeroUsesTheRmsFloor) {
  const double tau = 1.0, w = 1.0, tol = 0.01;
  const Series s = sample(20.0, 1e-3, [&](double t) { return std::exp(-t / tau); });
  const double floor = rms(s.y);
  EXPECT_NEAR(floor, std::sqrt(1.0 / 40.0), 1e-3);  // sqrt(tau / (2 T)) plus O(dt)
  const double c = (tau / w) * std::pow(std::exp(w / tau) - 1.0, 2.0);
  const double predicted = tau * std::log(c / (tol * floor));  // about 7.53 s
  const SteadyResult r = detect_steady(s.t, s.y, {w, tol, 2.0});
  ASSERT_TRUE(r.steady) << r.note;
  EXPECT_NEAR(predicted, 7.53, 0.01);
  EXPECT_NEAR(r.t_start, predicted, 5e-3);
  EXPECT_NEAR(r.mean, 0.0, 1e-7);
}

TEST(SteadyState, ZeroMeanOscillationIsSteady) {
  // Whole periods in every window: the window means are zero up to rounding.
  const Series s = sample(6.0, 1e-3, [](double t) { return std::sin(4.0 * 3.14159265358979 * t); });
  const SteadyResult r = detect_steady(s.t, s.y, {});
  ASSERT_TRUE(r.steady) << r.note;
  EXPECT_NEAR(r.t_start, 2.0, 1e-9);
  EXPECT_NEAR(r.mean, 0.0, 1e-3);
  EXPECT_NEAR(r.stddev, std::sqrt(0.5), 1e-3);
}

TEST(SteadyState, NoiseAroundZeroIsNotSteadyAndTheNoteSaysWhy) {
  // Uniform noise on [-1, 1] (rms 1/sqrt(3)) with 100 samples per window: a window mean
  // wanders by sqrt(2 / 3 / 100) = 0.082, i.e. 14 % of the rms floor, far beyond 1 %. The
  // generator's output is fixed by the standard, so the sequence is the same everywhere.
  std::mt19937_64 rng(2024);
  auto uniform = [&] { return 2.0 * static_cast<double>(rng() >> 11) * 0x1.0p-53 - 1.0; };
  const Series s = sample(10.0, 1e-2, [&](double) { return uniform(); });
  const SteadyResult r = detect_steady(s.t, s.y, {});
  EXPECT_FALSE(r.steady) << r.note;
  EXPECT_NE(r.note.find("sample noise alone"), std::string::npos) << r.note;
  EXPECT_NEAR(r.mean, 0.0, 4.0 / std::sqrt(3.0 * 200.0));
}

TEST(SteadyState, RecordShorterThanTwoWindowsIsNotSteady) {
  const Series s = sample(1.5, 1e-3, [](double) { return 3.0; });
  const SteadyResult r = detect_steady(s.t, s.y, {});
  EXPECT_FALSE(r.steady);
  EXPECT_NE(r.note.find("less than two windows"), std::string::npos) << r.note;
  EXPECT_DOUBLE_EQ(r.mean, 3.0);
  EXPECT_EQ(r.samples, s.t.size());
  EXPECT_FALSE(detect_steady({}, {}, {}).steady);
}

TEST(SteadyState, LateDisturbanceMovesTheStartPastIt) {
  // Constant, then a 10 % jump at t = 6 s: steady again only once both windows are past it.
  const Series s = sample(12.0, 1e-3, [](double t) { return t < 6.0 ? 1.0 : 1.1; });
  const SteadyResult r = detect_steady(s.t, s.y, {});
  ASSERT_TRUE(r.steady) << r.note;
  // For 7 < T < 8 the current window is all 1.1 and the previous one has 1.1 on (6, T - 1]:
  // m(T - w) = 1 + 0.1 (T - 7), change 0.1 (8 - T). The test passes from
  // 0.1 (8 - T) = 0.01 (1 + 0.1 (T - 7)), i.e. T = 7.97 / 1.01 = 7.8911 s.
  EXPECT_NEAR(r.t_start, 7.97 / 1.01, 2e-3);
  EXPECT_NEAR(r.mean, 1.1, 1e-12);
}

TEST(SteadyState, RejectsBadInput) {
  EXPECT_THROW(detect_steady({0, 1}, {1}, {}), Error);
  EXPECT_THROW(detect_steady({0, 1, 1}, {1, 1, 1}, {}), Error);
  EXPECT_THROW(detect_steady({0, NAN}, {1, 1}, {}), Error);
  EXPECT_THROW(detect_steady({0, 1}, {1, INFINITY}, {}), Error);
  EXPECT_THROW(detect_steady({0, 1}, {1, 1}, {0.0, 0.01, 2.0}), Error);
  EXPECT_THROW(detect_steady({0, 1}, {1, 1}, {1.0, -0.01, 2.0}), Error);
  EXPECT_THROW(detect_steady({0, 1}, {1, 1}, {1.0, 0.01, 0.0}), Error);
}

TEST(LinearFit, ExactOnALine) {
  const Series s = sample(10.0, 0.01, [](double t) { return 3.0 * t - 2.0; });
  double b = 0.0, r2 = 0.0;
  EXPECT_NEAR(linear_fit_slope(s.t, s.y, 2.0, 8.0, &b, &r2), 3.0, 1e-12);
  EXPECT_NEAR(b, -2.0, 1e-11);
  EXPECT_NEAR(r2, 1.0, 1e-12);
  EXPECT_NEAR(linear_fit_slope(s.t, s.y, 2.0, 8.0), 3.0, 1e-12);  // outputs optional
}

TEST(LinearFit, AccurateFarFromTimeZero) {
  // Centred sums keep the slope exact to rounding even at t around 1e6 s.
  Series s;
  for (int i = 0; i <= 1000; ++i) {
    s.t.push_back(1e6 + 0.001 * i);
    s.y.push_back(0.05 * (s.t.back() - 1e6) + 7.0);
  }
  EXPECT_NEAR(linear_fit_slope(s.t, s.y, 1e6, 1e6 + 1.0), 0.05, 1e-6);
}

TEST(LinearFit, NoisyLineGivesSlopeWithinStandardErrorAndR2BelowOne) {
  std::mt19937_64 rng(7);
  std::normal_distribution<double> noise(0.0, 0.01);
  const Series s = sample(3.0, 1e-3, [&](double t) { return 0.02 * t + noise(rng); });
  double r2 = 0.0;
  const double slope = linear_fit_slope(s.t, s.y, 1.0, 3.0, nullptr, &r2);
  // Standard error of the slope: sigma / sqrt(sum (t - tm)^2) = 0.01 / sqrt(2001 * 1/3).
  EXPECT_NEAR(slope, 0.02, 4.0 * 0.01 / std::sqrt(2001.0 / 3.0));
  EXPECT_GT(r2, 0.5);
  EXPECT_LT(r2, 1.0);
}

TEST(LinearFit, ConstantHasZeroSlopeAndR2One) {
  double r2 = 0.0;
  EXPECT_EQ(linear_fit_slope({0, 1, 2}, {4, 4, 4}, 0, 2, nullptr, &r2), 0.0);
  EXPECT_EQ(r2, 1.0);
}

TEST(LinearFit, NeedsTwoSamplesInTheInterval) {
  EXPECT_THROW(linear_fit_slope({0, 1, 2}, {0, 1, 2}, 0.5, 1.5), Error);
  EXPECT_THROW(linear_fit_slope({0, 1, 2}, {0, 1, 2}, 2.0, 1.0), Error);
  EXPECT_THROW(linear_fit_slope({0, 1}, {0, 1, 2}, 0.0, 1.0), Error);
}

// Mean 1 (+ slope t) plus AR(1) noise of standard deviation sigma and correlation time tau,
// sampled every dt. The variance of an n-sample mean of such noise is
//   sigma^2 / n * (1 + phi) / (1 - phi),  phi = exp(-dt / tau),
// so over a window w = n dt the window means' difference has standard error
//   s = sigma sqrt(2 (1 + phi) / ((1 - phi) n)).
Series drift_free_record() {
  return sample(4.0, 0.01, [](double) { return 1.0; });
}

Series correlated_noise(double t_end, double slope, double sigma, double tau, unsigned seed) {
  const double dt = 0.002;
  const double phi = std::exp(-dt / tau);
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> z(0.0, 1.0);
  double e = sigma * z(rng);
  return sample(t_end, dt, [&](double t) {
    e = phi * e + std::sqrt(1.0 - phi * phi) * sigma * z(rng);
    return 1.0 + slope * t + e;
  });
}

double expected_window_noise(double sigma, double tau, double w) {
  const double dt = 0.002, phi = std::exp(-dt / tau), n = w / dt;
  return sigma * std::sqrt(2.0 * (1.0 + phi) / ((1.0 - phi) * n));
}

// Correlated noise (correlation time w/50) of 1.4 % per window-mean difference: the fixed 1 %
// test passes only by chance, the 2-sigma noise-scaled one on ~95 % of records, and the
// batch-means noise matches the closed form (its median over 20 records within 20 %).
TEST(SteadyState, NoiseScaledToleranceMeetsTheNoiseItMeasures) {
  SteadyOptions fixed{1.0, 0.01, 1.0};
  SteadyOptions scaled = fixed;
  scaled.noise_sigmas = 2.0;
  const double expected = expected_window_noise(0.05, 0.02, 1.0);
  ASSERT_NEAR(expected, 0.0141, 0.0002);
  int steady_fixed = 0, steady_scaled = 0;
  std::vector<double> noise;
  for (unsigned seed = 1; seed <= 20; ++seed) {
    const Series s = correlated_noise(5.0, 0.0, 0.05, 0.02, seed);
    const SteadyResult f = detect_steady(s.t, s.y, fixed);
    const SteadyResult r = detect_steady(s.t, s.y, scaled);
    steady_fixed += f.steady;
    steady_scaled += r.steady;
    EXPECT_EQ(f.applied_tolerance, 0.01);
    EXPECT_TRUE(std::isnan(f.window_noise));
    ASSERT_TRUE(std::isfinite(r.window_noise));
    EXPECT_NEAR(r.applied_tolerance, std::max(0.01, 2.0 * r.window_noise), 1e-15);
    EXPECT_NE(r.note.find("noise-scaled"), std::string::npos) << r.note;
    noise.push_back(r.window_noise);
  }
  std::sort(noise.begin(), noise.end());
  const double median = 0.5 * (noise[9] + noise[10]);
  EXPECT_NEAR(median, expected, 0.2 * expected);
  EXPECT_GE(steady_scaled, 17);
  EXPECT_LE(steady_fixed, 15);
  EXPECT_GT(steady_scaled, steady_fixed);
}

// A drift of 10 %/s moves each window mean by ~7 %: no noise allowance may call it steady,
// and very noisy records get at most max_tolerance.
TEST(SteadyState, NoiseScaledToleranceIsCappedAndKeepsRejectingDrift) {
  SteadyOptions scaled{1.0, 0.01, 1.0};
  scaled.noise_sigmas = 2.0;
  scaled.max_tolerance = 0.05;
  for (unsigned seed = 1; seed <= 5; ++seed) {
    const Series drift = correlated_noise(5.0, 0.1, 0.03, 0.05, seed);
    const SteadyResult d = detect_steady(drift.t, drift.y, scaled);
    EXPECT_FALSE(d.steady) << d.note;
    EXPECT_LT(d.applied_tolerance, 0.05);
    const Series loud = correlated_noise(5.0, 0.0, 0.5, 0.05, seed);
    const SteadyResult l = detect_steady(loud.t, loud.y, scaled);
    EXPECT_GT(2.0 * l.window_noise, 0.05);
    EXPECT_EQ(l.applied_tolerance, 0.05);
    EXPECT_NE(l.note.find("capped at 5%"), std::string::npos) << l.note;
  }
  SteadyOptions bad = scaled;
  bad.max_tolerance = 0.005;  // below the fixed tolerance
  EXPECT_THROW(detect_steady(drift_free_record().t, drift_free_record().y, bad), Error);
  bad = scaled;
  bad.noise_sigmas = -1.0;
  EXPECT_THROW(detect_steady(drift_free_record().t, drift_free_record().y, bad), Error);
}

TEST(SteadyJson, CarriesEveryFieldWithUnitSuffixedKeys) {
  SteadyResult r;
  r.steady = true;
  r.t_start = 3.5;
  r.t_end = 7.0;
  r.mean = 1.25;
  r.stddev = 0.125;
  r.samples = 2000;
  r.average_from = 5.0;
  r.note = "steady from t = 3.5 s";
  r.applied_tolerance = 0.02;
  r.window_noise = 0.01;
  const nlohmann::json j = steady_to_json(r, "N");
  EXPECT_EQ(j.dump(), "{\"applied_tolerance\":0.02,\"average_from_s\":5.0,\"mean_N\":1.25,"
                      "\"note\":\"steady from t = 3.5 s\",\"samples\":2000,\"stddev_N\":0.125,\"steady\":true,"
                      "\"t_end_s\":7.0,\"t_start_s\":3.5,\"window_noise\":0.01}");
  r.window_noise = NAN;  // not measured: left out
  EXPECT_FALSE(steady_to_json(r, "N").contains("window_noise"));
  EXPECT_THROW(steady_to_json(r, ""), Error);
}

}  // namespace
}  // namespace helica
