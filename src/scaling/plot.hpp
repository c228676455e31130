// Predicted-versus-actual figure (PNG and SVG) for scaling comparisons: the data go to a CSV and
// Debian's matplotlib draws it through src/scaling/plot_scaling.py.
#pragma once

#include <limits>
#include <string>
#include <vector>

namespace helica::scaling {

struct PlotPoint {
  std::string quantity;  // panel: "power" or "velocity"
  std::string unit;      // "W", "m/s"
  std::string label;     // shown next to the point (the speed)
  double predicted = 0.0;
  double actual = 0.0;
  // Error bars (e.g. standard errors of means over replicates); NaN: none.
  double predicted_error = std::numeric_limits<double>::quiet_NaN();
  double actual_error = std::numeric_limits<double>::quiet_NaN();
};

// Writes PREFIX.csv and runs the plot script to make PREFIX.png and PREFIX.svg. Throws
// helica::Error with what to install when no python3 with matplotlib is found, or when the script
// fails. The interpreter is $HELICA_PYTHON if set, else python3 on PATH, else /usr/bin/python3
// (Debian's, which python3-matplotlib installs into), whichever first imports matplotlib.
void write_comparison_plot(const std::string& prefix, const std::vector<PlotPoint>& points, const std::string& title);

// `name` (a plot script) next to the running executable (CMake copies it there), one folder up,
// or in `source_dir`; plot_scaling.py by default. Throws helica::Error listing where it looked.
std::string find_plot_script(const std::string& name = "plot_scaling.py", const std::string& source_dir = "");
// The interpreter as described above; with `only` non-empty, that one alone is tried (tests use
// a path without matplotlib to take the missing-matplotlib path). Throws helica::Error saying
// what to install.
std::string find_python_with_matplotlib(const std::string& only = "");
// Runs `python script args...` (no shell) with find_python_with_matplotlib(python); throws
// helica::Error naming the script and `data` (what the figure was drawn from) when it fails.
void run_plot_script(const std::string& script, const std::vector<std::string>& args, const std::string& data,
                     const std::string& python = "");

}  // namespace helica::scaling
