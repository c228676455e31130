#include "io/csv.hpp"

#include <charconv>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <system_error>

#include <fmt/format.h>

#include "core/error.hpp"
#include "io/atomic_file.hpp"

namespace helica {
namespace {

constexpr const char* kHeaderComment = "# helica time series";

void check_columns(const std::string& path, const std::vector<std::string>& columns) {
  if (columns.empty()) throw Error(fmt::format("{}: time series needs at least one column", path));
  for (std::size_t i = 0; i < columns.size(); ++i) {
    const std::string& c = columns[i];
    if (c.empty()) throw Error(fmt::format("{}: column {} has an empty name", path, i));
    // These characters would break the one-line, comma-separated header.
    if (c.find_first_of(",\n\r\"#") != std::string::npos || c.front() == ' ' || c.back() == ' ')
      throw Error(fmt::format("{}: column name '{}' must not contain commas, quotes, '#', line "
                              "breaks or surrounding spaces",
                              path, c));
    for (std::size_t j = 0; j < i; ++j)
      if (columns[j] == c) throw Error(fmt::format("{}: column name '{}' appears twice", path, c));
  }
}

std::string join(const std::vector<std::string>& columns) {
  std::string out;
  for (std::size_t i = 0; i < columns.size(); ++i) {
    if (i) out += ',';
    out += columns[i];
  }
  return out;
}

std::vector<std::string> split(const std::string& line) {
  std::vector<std::string> parts;
  std::size_t start = 0;
  while (true) {
    const std::size_t comma = line.find(',', start);
    std::string field = line.substr(start, comma == std::string::npos ? std::string::npos
                                                                      : comma - start);
    const auto b = field.find_first_not_of(" \t");
    const auto e = field.find_last_not_of(" \t");
    parts.push_back(b == std::string::npos ? std::string() : field.substr(b, e - b + 1));
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  return parts;
}

void append_row(std::string& body, const std::vector<double>& row) {
  for (std::size_t i = 0; i < row.size(); ++i) {
    if (i) body += ',';
    // fmt's default for double is the shortest string that reads back to the same value.
    fmt::format_to(std::back_inserter(body), "{}", row[i]);
  }
  body += '\n';
}

}  // namespace

TimeSeriesWriter::TimeSeriesWriter(std::string path, std::vector<std::string> columns)
    : path_(std::move(path)), columns_(std::move(columns)) {
  check_columns(path_, columns_);
}

void TimeSeriesWriter::append(const std::vector<double>& row) {
  if (row.size() != columns_.size())
    throw Error(fmt::format("{}: row has {} values but the time series has {} columns ({})",
                            path_, row.size(), columns_.size(), join(columns_)));
  if (!std::isfinite(row[0]))
    throw Error(fmt::format("{}: row {} has a non-finite value {} in the time column '{}'", path_,
                            rows_, row[0], columns_[0]));
  // Analysis needs strictly increasing time; a repeat usually means a restart wrote the
  // checkpoint's row a second time.
  if (rows_ > 0 && !(row[0] > last_time_))
    throw Error(fmt::format("{}: time must increase from row to row, but row {} has {} = {} after "
                            "{}",
                            path_, rows_, columns_[0], row[0], last_time_));
  append_row(body_, row);
  last_time_ = row[0];
  ++rows_;
}

void TimeSeriesWriter::flush() {
  std::string text;
  text.reserve(body_.size() + 64);
  text += kHeaderComment;
  text += '\n';
  text += join(columns_);
  text += '\n';
  text += body_;
  write_file_atomic(path_, text);
}

std::vector<std::vector<double>> read_time_series(const std::string& path,
                                                  std::vector<std::string>* columns) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw IoError(fmt::format("{}: cannot open time series for reading", path));
  std::vector<std::string> names;
  std::vector<std::vector<double>> rows;
  std::string line;
  std::size_t line_no = 0;
  bool have_names = false;
  while (std::getline(in, line)) {
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty() || line.front() == '#') continue;
    auto fields = split(line);
    if (!have_names) {
      names = std::move(fields);
      check_columns(fmt::format("{}:{}", path, line_no), names);
      have_names = true;
      continue;
    }
    if (fields.size() != names.size())
      throw Error(fmt::format("{}:{}: row has {} values, header has {} columns", path, line_no,
                              fields.size(), names.size()));
    std::vector<double> row(fields.size());
    for (std::size_t i = 0; i < fields.size(); ++i) {
      const std::string& f = fields[i];
      const char* first = f.data();
      const char* last = f.data() + f.size();
      // from_chars is locale-independent, unlike strtod; it also reads "nan" and "inf".
      auto [ptr, ec] = std::from_chars(first, last, row[i]);
      if (f.empty() || ec != std::errc() || ptr != last)
        throw Error(fmt::format("{}:{}: column '{}': '{}' is not a number", path, line_no,
                                names[i], f));
    }
    rows.push_back(std::move(row));
  }
  if (!have_names) throw Error(fmt::format("{}: no column header line found", path));
  if (columns) *columns = std::move(names);
  return rows;
}

std::string csv_number(double v) { return std::isfinite(v) ? fmt::format("{}", v) : std::string(); }

}  // namespace helica
