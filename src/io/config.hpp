// Checked access to TOML configuration files: every key read is recorded, and finish()
// rejects keys nobody asked for, naming file, line and key and suggesting the closest one.
#pragma once

#include <memory>
#include <optional>
#include <set>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

#include "core/types.hpp"

namespace toml {
inline namespace v3 {
class table;
class node;
}  // namespace v3
}  // namespace toml

namespace helica {

class ConfigTable {
 public:
  ConfigTable(const toml::table* table, std::shared_ptr<const std::string> file, std::string path);

  bool has(std::string_view key) const;
  std::vector<std::string> keys() const;

  double get_double(std::string_view key, double fallback) const;
  double require_double(std::string_view key) const;
  long long get_int(std::string_view key, long long fallback) const;
  long long require_int(std::string_view key) const;
  bool get_bool(std::string_view key, bool fallback) const;
  std::string get_string(std::string_view key, const std::string& fallback) const;
  std::string require_string(std::string_view key) const;
  Vec3 get_vec3(std::string_view key, const Vec3& fallback) const;
  Vec3 require_vec3(std::string_view key) const;
  std::vector<double> get_doubles(std::string_view key) const;  // empty if absent
  // Array of arrays of numbers, e.g. spheres = [[x, y, z, r], ...]; each row must have
  // `columns` entries (0: any). Empty if absent.
  std::vector<std::vector<double>> get_double_rows(std::string_view key, std::size_t columns = 0) const;
  // Array of strings, e.g. designs = ["a.toml", "b.toml"]. Empty if absent.
  std::vector<std::string> get_strings(std::string_view key) const;
  // Array whose elements are each a number or a string, e.g. gravity = ["earth", 1.62].
  // Empty if absent; any other element type is an error naming the key.
  std::vector<std::variant<double, std::string>> get_numbers_or_strings(std::string_view key) const;
  bool is_string(std::string_view key) const;
  bool is_table(std::string_view key) const;
  bool is_array(std::string_view key) const;

  // Array of tables ([[key]]): one ConfigTable each.
  std::vector<ConfigTable> table_array(std::string_view key) const;
  std::optional<ConfigTable> table(std::string_view key) const;
  ConfigTable require_table(std::string_view key) const;

  // Range-checked reads: the error names the allowed range.
  double get_positive(std::string_view key, double fallback) const;
  double require_positive(std::string_view key) const;
  double get_in_range(std::string_view key, double fallback, double lo, double hi, bool lo_open,
                      bool hi_open) const;

  // Marks a key as known without reading it (for keys handled elsewhere).
  void accept(std::string_view key) const;
  // Throws helica::Error for every key present but never read or accepted.
  void finish() const;

  // "file:line:col: [section] key" for messages about a key (or the table itself).
  std::string where(std::string_view key = {}) const;
  [[noreturn]] void fail(std::string_view key, const std::string& reason) const;

  const std::string& file() const { return *file_; }
  const std::string& path() const { return path_; }

 private:
  const toml::node* node(std::string_view key) const;
  const toml::table* table_;
  std::shared_ptr<const std::string> file_;
  std::string path_;
  mutable std::shared_ptr<std::set<std::string>> known_;
};

// Owns a parsed document; root() gives the checked view of its top-level table.
class ConfigDocument {
 public:
  static ConfigDocument from_file(const std::string& path);
  static ConfigDocument from_string(const std::string& text, const std::string& name = "<string>");
  ConfigDocument(ConfigDocument&&) noexcept;
  ConfigDocument& operator=(ConfigDocument&&) noexcept;
  ~ConfigDocument();

  const ConfigTable& root() const { return *root_; }
  // Directory of the file, so that relative paths in it resolve against it.
  const std::string& directory() const { return directory_; }
  // Hash of the file's bytes (FNV-1a 64, hex), recorded in summaries.
  const std::string& content_hash() const { return hash_; }

 private:
  ConfigDocument() = default;
  std::unique_ptr<toml::table> table_;
  std::unique_ptr<ConfigTable> root_;
  std::string directory_;
  std::string hash_;
};

}  // namespace helica
