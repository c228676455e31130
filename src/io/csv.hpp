// Time-series CSV output for forces, torques, power and kinematics, rewritten atomically on
// every flush so that a reader (or a restart after a crash) only ever sees whole rows.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

namespace helica {

// Accumulates rows in memory and rewrites the whole file on flush(). The first column is
// time; column names carry their unit ("time_s", "force_x_N").
//
// File layout: a comment line "# helica time series", a line of comma-separated column
// names, then one line per row with every number printed in shortest round-trip form.
class TimeSeriesWriter {
 public:
  TimeSeriesWriter(std::string path, std::vector<std::string> columns);

  // Throws if the row size differs from the column count, or the time value is not finite or
  // not later than the previous row's. Other values may be NaN or infinite.
  void append(const std::vector<double>& row);
  // Rewrites the file (temporary + rename).
  void flush();

  const std::string& path() const { return path_; }
  const std::vector<std::string>& columns() const { return columns_; }
  std::size_t rows() const { return rows_; }

 private:
  std::string path_;
  std::vector<std::string> columns_;
  std::string body_;  // rows already formatted, so flush() costs one write
  std::size_t rows_ = 0;
  double last_time_ = 0.0;
};

// Reads a file in the layout above (comment lines starting with '#' are skipped; the first
// other line holds the column names). Throws naming file and line on malformed input.
std::vector<std::vector<double>> read_time_series(const std::string& path,
                                                  std::vector<std::string>* columns = nullptr);

// A number as a CSV cell: the shortest text that reads back as the same double, or an empty
// cell for NaN and infinities (a value that does not exist in that row).
std::string csv_number(double v);

}  // namespace helica
