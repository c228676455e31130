// Checked access to TOML configuration files: every key read is recorded, and finish()
// rejects keys nobody asked for, naming file, line and key and suggesting the closest one.
// A config may name a base to inherit from (`extends = "base.toml"`, relative to the config).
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

// One file's part of a table: a config that extends a base sees its own table first, then the
// base's (and the base's base's) under the same path.
struct ConfigLayer {
  const toml::table* table;
  std::shared_ptr<const std::string> file;
};

class ConfigTable {
 public:
  ConfigTable(const toml::table* table, std::shared_ptr<const std::string> file, std::string path);
  // Layers in order of precedence: a key is read from the first layer that has it; a table is
  // the union of the layers' tables of that name (merged key by key the same way); an array,
  // arrays of tables ([[bodies]]) included, is taken whole from the first layer that has it.
  ConfigTable(std::vector<ConfigLayer> layers, std::string path);

  bool has(std::string_view key) const;
  std::vector<std::string> keys() const;

  double get_double(std::string_view key, double fallback) const;
  double require_double(std::string_view key) const;
  long long get_int(std::string_view key, long long fallback) const;
  // An integer in [lo, hi], checked before it is narrowed to the int the caller keeps.
  int get_int_in_range(std::string_view key, int fallback, int lo, int hi) const;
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

  // A file path: relative ones resolve against the folder of the config file that gives the
  // key (a base's own folder for a key it holds), `fallback` against this config's folder;
  // absolute and lexically normal. `fallback` empty and the key absent: "".
  std::string get_path(std::string_view key, const std::string& fallback = "") const;
  // An array of file paths (designs = ["a.toml", ...]), each resolved as get_path's. Empty if absent.
  std::vector<std::string> get_paths(std::string_view key) const;

  // "file:line:col: [section] key" for messages about a key (or the table itself), naming the
  // file that holds it.
  std::string where(std::string_view key = {}) const;
  [[noreturn]] void fail(std::string_view key, const std::string& reason) const;
  // A required key or section (what: "is" / "section is") that is absent: the error names the
  // key of this table closest to it, which is then most likely a misspelling of it.
  [[noreturn]] void fail_missing(std::string_view key, const char* what) const;

  const std::string& file() const { return *layers_.front().file; }  // the config itself
  const std::string& path() const { return path_; }

 private:
  const toml::node* node(std::string_view key) const;
  const ConfigLayer* layer_of(std::string_view key) const;  // the first layer with the key
  std::vector<ConfigLayer> layers_;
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
  // Hash of the file's bytes and its bases' (FNV-1a 64, hex), recorded in summaries.
  const std::string& content_hash() const { return hash_; }
  // The files it is made of: the config, then its base, then the base's base, ...
  const std::vector<std::string>& files() const { return files_; }
  // The config with its bases merged in, as TOML text (what `helica info --resolved` prints).
  std::string resolved_toml() const;

 private:
  ConfigDocument() = default;
  // The config at `path` and its bases; `chain` holds the configs that extend this one (a
  // base met again is a cycle).
  static ConfigDocument load(const std::string& path, std::vector<std::string>& chain);
  std::vector<std::unique_ptr<toml::table>> tables_;  // one per file, the config first
  std::vector<std::shared_ptr<const std::string>> names_;
  std::vector<std::string> files_;
  std::string hashed_text_;  // the texts the content hash is of
  std::unique_ptr<ConfigTable> root_;
  std::string directory_;
  std::string hash_;
};

}  // namespace helica
