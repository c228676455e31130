// Run summaries (summary.json) and the throttled progress line printed during long runs.
// The summary is written atomically so a crash never leaves a truncated JSON file.
#pragma once

#include <functional>
#include <iosfwd>
#include <string>

#include <nlohmann/json.hpp>

namespace helica {

// Pretty-printed (2-space indent) with a trailing newline. NaN and infinity become null,
// as JSON has no spelling for them.
void write_json_atomic(const std::string& path, const nlohmann::json& value);

// Wall time as h:mm:ss; "unknown" for a negative or non-finite one.
std::string format_duration(double seconds);

// Prints "t = ... s / ... s (..%) | ... steps/s | ... particle-steps/s | ETA h:mm:ss" at most
// once per interval_s of wall time. Rates are measured since the previous printed line, so
// they follow slow-downs (for example while the bed is still being filled).
class ProgressLine {
 public:
  using Clock = std::function<double()>;  // wall time in seconds, any fixed origin

  // The default clock is std::chrono::steady_clock; the default stream is std::cerr.
  explicit ProgressLine(double interval_s = 10.0, long long particles = 0,
                        std::ostream* out = nullptr, Clock clock = {});

  // Particle count for particle-steps/s; it may change as particles are inserted or removed.
  void set_particles(long long particles) { particles_ = particles; }

  // Call every step (cheap: one clock read). The first call only starts the clock. Returns
  // true when a line was printed. sim_end <= 0: open-ended, the line shows no share and no ETA.
  bool update(double sim_time, long long step, double sim_end);

  // The line update() would print now, without the throttle; for tests and final reports.
  std::string format(double sim_time, long long step, double sim_end, double now) const;

 private:
  double interval_s_;
  long long particles_;
  std::ostream* out_;
  Clock clock_;
  bool started_ = false;
  double last_wall_ = 0.0;
  double last_sim_ = 0.0;
  long long last_step_ = 0;
};

}  // namespace helica
