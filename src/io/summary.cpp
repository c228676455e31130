#include "io/summary.hpp"

#include <chrono>
#include <cmath>
#include <iostream>

#include <fmt/format.h>

#include "core/error.hpp"
#include "io/atomic_file.hpp"

namespace helica {

void write_json_atomic(const std::string& path, const nlohmann::json& value) {
  std::string text;
  try {
    text = value.dump(2);
  } catch (const nlohmann::json::exception& e) {
    // dump() throws on invalid UTF-8 in strings, e.g. a mangled file name.
    throw Error(fmt::format("{}: cannot serialise summary: {}", path, e.what()));
  }
  text += '\n';
  write_file_atomic(path, text);
}

std::string format_duration(double seconds) {
  if (!std::isfinite(seconds) || seconds < 0.0) return "unknown";
  const auto total = static_cast<long long>(std::llround(seconds));
  return fmt::format("{}:{:02}:{:02}", total / 3600, (total / 60) % 60, total % 60);
}

ProgressLine::ProgressLine(double interval_s, long long particles, std::ostream* out, Clock clock)
    : interval_s_(interval_s), particles_(particles), out_(out ? out : &std::cerr),
      clock_(std::move(clock)) {
  if (!(interval_s_ >= 0.0) || !std::isfinite(interval_s_))
    throw Error(fmt::format("progress line: interval {} s must be a finite number >= 0",
                            interval_s_));
  if (!clock_) {
    clock_ = [] {
      return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch())
          .count();
    };
  }
}

std::string ProgressLine::format(double sim_time, long long step, double sim_end,
                                 double now) const {
  const double wall = now - last_wall_;
  const double steps_per_s = wall > 0.0 ? static_cast<double>(step - last_step_) / wall : 0.0;
  const double sim_per_s = wall > 0.0 ? (sim_time - last_sim_) / wall : 0.0;
  if (!(sim_end > 0.0)) {
    // Open-ended (a bed settling until it rests): no end to reach, no share of it, no ETA.
    return fmt::format("t = {:.4g} s | {:.3g} steps/s | {:.3g} particle-steps/s", sim_time, steps_per_s,
                       steps_per_s * static_cast<double>(particles_));
  }
  const double eta = sim_per_s > 0.0 ? (sim_end - sim_time) / sim_per_s : -1.0;
  const double percent = 100.0 * sim_time / sim_end;
  return fmt::format("t = {:.4g} s / {:.4g} s ({:.1f}%) | {:.3g} steps/s | {:.3g} particle-steps/s "
                     "| ETA {}",
                     sim_time, sim_end, percent, steps_per_s,
                     steps_per_s * static_cast<double>(particles_), format_duration(eta));
}

bool ProgressLine::update(double sim_time, long long step, double sim_end) {
  const double now = clock_();
  if (!started_) {
    started_ = true;
    last_wall_ = now;
    last_sim_ = sim_time;
    last_step_ = step;
    return false;
  }
  if (now - last_wall_ < interval_s_) return false;
  *out_ << format(sim_time, step, sim_end, now) << '\n';
  out_->flush();
  last_wall_ = now;
  last_sim_ = sim_time;
  last_step_ = step;
  return true;
}

}  // namespace helica
