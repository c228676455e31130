#include "app/series_record.hpp"

#include <algorithm>
#include <cstdint>
#include <cstring>

#include <fmt/format.h>

#include "core/error.hpp"

namespace helica {

namespace {

constexpr char kTag[8] = {'H', 'S', 'E', 'R', 'I', 'E', 'S', '1'};

void put_u64(std::string& out, std::uint64_t v) { out.append(reinterpret_cast<const char*>(&v), sizeof(v)); }

struct Cursor {
  const std::string& bytes;
  std::size_t at = 0;
  void need(std::size_t n) const {
    if (n > bytes.size() - at) throw Error("run record in the checkpoint is truncated");
  }
  std::uint64_t u64() {
    need(sizeof(std::uint64_t));
    std::uint64_t v;
    std::memcpy(&v, bytes.data() + at, sizeof(v));
    at += sizeof(v);
    return v;
  }
};

}  // namespace

std::size_t SeriesRecord::index(const std::string& name) const {
  const auto it = std::find(columns.begin(), columns.end(), name);
  if (it == columns.end()) throw Error(fmt::format("the run's time series has no column '{}'", name));
  return static_cast<std::size_t>(it - columns.begin());
}

bool SeriesRecord::has(const std::string& name) const {
  return std::find(columns.begin(), columns.end(), name) != columns.end();
}

std::vector<double> SeriesRecord::column(const std::string& name) const {
  const std::size_t c = index(name);
  std::vector<double> out;
  out.reserve(rows.size());
  for (const auto& r : rows) out.push_back(r[c]);
  return out;
}

std::string SeriesRecord::serialize() const {
  std::string out(kTag, sizeof(kTag));
  put_u64(out, columns.size());
  for (const auto& c : columns) {
    put_u64(out, c.size());
    out += c;
  }
  put_u64(out, rows.size());
  for (const auto& r : rows) out.append(reinterpret_cast<const char*>(r.data()), r.size() * sizeof(double));
  return out;
}

SeriesRecord SeriesRecord::deserialize(const std::string& bytes) {
  if (bytes.size() < sizeof(kTag) || std::memcmp(bytes.data(), kTag, sizeof(kTag)) != 0) {
    throw Error("the checkpoint holds no run record (it is not a run's checkpoint)");
  }
  Cursor c{bytes, sizeof(kTag)};
  SeriesRecord s;
  const std::uint64_t ncol = c.u64();
  if (ncol == 0 || ncol > (bytes.size() - c.at) / sizeof(std::uint64_t)) {
    throw Error("run record in the checkpoint has an implausible column count");
  }
  for (std::uint64_t i = 0; i < ncol; ++i) {
    const std::uint64_t n = c.u64();
    c.need(n);
    s.columns.emplace_back(bytes.data() + c.at, n);
    c.at += n;
  }
  const std::uint64_t nrow = c.u64();
  const std::size_t row_bytes = ncol * sizeof(double);
  if (nrow > (bytes.size() - c.at) / row_bytes || (bytes.size() - c.at) != nrow * row_bytes) {
    throw Error("run record in the checkpoint is truncated or has trailing bytes");
  }
  s.rows.assign(nrow, std::vector<double>(ncol));
  for (auto& r : s.rows) {
    std::memcpy(r.data(), bytes.data() + c.at, row_bytes);
    c.at += row_bytes;
  }
  return s;
}

}  // namespace helica
