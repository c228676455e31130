// The tiny bed and wheeled craft that the vehicle and study tests share (one text, so the two
// suites keep testing the same setup): a 5 cm x 4 cm box of 4 mm glass spheres filled to 2 cm
// (~700 grains), and a plain 2 cm wheel (1.5 cm wide, 50 g) on a 0.3 kg craft resting on it.
// Values are strings so that each test's config text stays exactly what it was.
#pragma once

#include <string>

namespace helica::test {

struct TinyBed {
  std::string gravity = "earth";
  std::string settle_time_max = "0.6";
  std::string bed_file;    // [bed] file; empty: the default (in the output folder)
  std::string duration = "0.15";
  std::string output_dir;  // [output] directory; empty: the default
};

// [environment] to [output]; callers append the bodies and the vehicle.
inline std::string tiny_bed_toml(const TinyBed& b) {
  return R"([environment]
gravity = ")" + b.gravity + R"("
[medium]
material = "glass_beads"
shape = "sphere"
diameter = 0.004
[container]
type = "box"
max = [0.05, 0.04, 0.2]
material = "abs"
[bed]
fill_height = 0.02
seed = 5
settle_time_max = )" + b.settle_time_max + R"(
settle_drag_rate = 30.0
)" + (b.bed_file.empty() ? "" : "file = \"" + b.bed_file + "\"\n") +
         R"([simulation]
duration = )" + b.duration + R"(
threads = 1
[output]
)" + (b.output_dir.empty() ? "" : "directory = \"" + b.output_dir + "\"\n") +
         R"(series_interval = 0.001
checkpoint_interval = 0.05
progress_interval = 0
)";
}

struct TinyWheelCraft {
  std::string steady_window = "0.02";
  std::string average_last = "0.04";
  std::string rpm = "60";
  std::string motor_extra;  // more [[vehicle.motors]] lines before its mass, e.g. "ramp_time = 0.002\n"
};

// The wheel body and the [vehicle] that drives it (starts with a newline).
inline std::string tiny_wheel_craft_toml(const TinyWheelCraft& c) {
  return R"(
[[bodies]]
name = "wheel"
[bodies.wheel]
diameter = 0.02
width = 0.015
[bodies.pose]
position = [0.025, 0.02, 0.031]
[vehicle]
mass = 0.3
servo_time_constant = 0.005
steady_window = )" + c.steady_window + R"(
average_last = )" + c.average_last + R"(
[vehicle.chassis]
size = [0.02, 0.02, 0.01]
position = [0.025, 0.02, 0.031]
[[vehicle.motors]]
body = "wheel"
rpm = )" + c.rpm + "\n" + c.motor_extra +
         R"(mass = 0.05
)";
}

}  // namespace helica::test
