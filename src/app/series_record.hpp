// A run's time series held in memory: the rows series.csv is written from, checkpointed with the
// run, and what the steady-state summaries are computed from (the file is never read back).
#pragma once

#include <cstddef>
#include <string>
#include <vector>

namespace helica {

struct SeriesRecord {
  std::vector<std::string> columns;        // names with units; the first is "time_s"
  std::vector<std::vector<double>> rows;   // one per recorded step, columns.size() values each

  // Index of the named column; throws helica::Error naming it when absent.
  std::size_t index(const std::string& name) const;
  bool has(const std::string& name) const;
  // The values of one column over all rows.
  std::vector<double> column(const std::string& name) const;

  // Bytes for a checkpoint's job state, and back (throws helica::Error on bytes that are not a
  // record: wrong tag, truncated, rows of the wrong width).
  std::string serialize() const;
  static SeriesRecord deserialize(const std::string& bytes);
};

}  // namespace helica
