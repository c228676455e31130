#include "io/config.hpp"

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <toml++/toml.h>

#include <fmt/format.h>
#include <fmt/ranges.h>

#include "core/error.hpp"
#include "core/text.hpp"
#include "io/hash.hpp"

namespace helica {

ConfigTable::ConfigTable(const toml::table* table, std::shared_ptr<const std::string> file,
                         std::string path)
    : ConfigTable(std::vector<ConfigLayer>{{table, std::move(file)}}, std::move(path)) {}

ConfigTable::ConfigTable(std::vector<ConfigLayer> layers, std::string path)
    : layers_(std::move(layers)), path_(std::move(path)), known_(std::make_shared<std::set<std::string>>()) {
  if (layers_.empty()) throw std::logic_error("ConfigTable needs at least one layer");
}

const ConfigLayer* ConfigTable::layer_of(std::string_view key) const {
  for (const ConfigLayer& l : layers_) {
    if (l.table->get(key)) return &l;
  }
  return nullptr;
}

const toml::node* ConfigTable::node(std::string_view key) const {
  known_->insert(std::string(key));
  const ConfigLayer* l = layer_of(key);
  return l ? l->table->get(key) : nullptr;
}

bool ConfigTable::has(std::string_view key) const { return node(key) != nullptr; }

std::vector<std::string> ConfigTable::keys() const {
  std::vector<std::string> out;
  for (const ConfigLayer& l : layers_) {
    for (const auto& [k, v] : *l.table) {
      if (std::find(out.begin(), out.end(), k.str()) == out.end()) out.emplace_back(k.str());
    }
  }
  return out;
}

std::string ConfigTable::get_path(std::string_view key, const std::string& fallback) const {
  namespace fs = std::filesystem;
  const ConfigLayer* l = layer_of(key);
  const std::string value = has(key) ? get_string(key, "") : fallback;
  if (value.empty()) return value;
  const fs::path p(value);
  if (p.is_absolute()) return p.lexically_normal().string();
  const std::string& file = l ? *l->file : *layers_.front().file;
  return (fs::absolute(fs::path(file)).parent_path() / p).lexically_normal().string();
}

std::vector<std::string> ConfigTable::get_paths(std::string_view key) const {
  namespace fs = std::filesystem;
  const ConfigLayer* l = layer_of(key);
  std::vector<std::string> out;
  for (const std::string& value : get_strings(key)) {
    const fs::path p(value);
    const fs::path dir = fs::absolute(fs::path(l ? *l->file : *layers_.front().file)).parent_path();
    out.push_back((p.is_absolute() ? p : dir / p).lexically_normal().string());
  }
  return out;
}

std::string ConfigTable::where(std::string_view key) const {
  const ConfigLayer* l = key.empty() ? nullptr : layer_of(key);
  const toml::table* t = l ? l->table : layers_.front().table;
  const toml::node* n = key.empty() ? t : t->get(key);
  std::string loc = l ? *l->file : *layers_.front().file;
  if (n && n->source().begin.line > 0) {
    loc += fmt::format(":{}:{}", n->source().begin.line, n->source().begin.column);
  } else if (t->source().begin.line > 0) {
    loc += fmt::format(":{}", t->source().begin.line);
  }
  std::string section = path_.empty() ? std::string("top level") : "[" + path_ + "]";
  if (key.empty()) return fmt::format("{}: {}", loc, section);
  return fmt::format("{}: {} key '{}'", loc, section, key);
}

void ConfigTable::fail(std::string_view key, const std::string& reason) const {
  throw Error(fmt::format("{}: {}", where(key), reason));
}

static const char* type_name(const toml::node& n) {
  switch (n.type()) {
    case toml::node_type::string: return "a string";
    case toml::node_type::integer: return "an integer";
    case toml::node_type::floating_point: return "a number";
    case toml::node_type::boolean: return "a boolean";
    case toml::node_type::array: return "an array";
    case toml::node_type::table: return "a table";
    default: return "a date/time";
  }
}

static std::optional<double> as_number(const toml::node& n) {
  if (auto v = n.value_exact<double>()) return *v;
  if (auto v = n.value_exact<int64_t>()) return static_cast<double>(*v);
  return std::nullopt;
}

double ConfigTable::get_double(std::string_view key, double fallback) const {
  const toml::node* n = node(key);
  if (!n) return fallback;
  auto v = as_number(*n);
  if (!v) fail(key, fmt::format("expected a number, got {}", type_name(*n)));
  if (!std::isfinite(*v)) fail(key, "value must be finite");
  return *v;
}

double ConfigTable::require_double(std::string_view key) const {
  if (!has(key)) fail_missing(key, "is");
  return get_double(key, 0.0);
}

long long ConfigTable::get_int(std::string_view key, long long fallback) const {
  const toml::node* n = node(key);
  if (!n) return fallback;
  auto v = n->value_exact<int64_t>();
  if (!v) fail(key, fmt::format("expected an integer, got {}", type_name(*n)));
  return *v;
}

int ConfigTable::get_int_in_range(std::string_view key, int fallback, int lo, int hi) const {
  const long long v = get_int(key, fallback);
  if (v < lo || v > hi) fail(key, fmt::format("must be in [{}, {}], got {}", lo, hi, v));
  return static_cast<int>(v);
}

long long ConfigTable::require_int(std::string_view key) const {
  if (!has(key)) fail_missing(key, "is");
  return get_int(key, 0);
}

bool ConfigTable::get_bool(std::string_view key, bool fallback) const {
  const toml::node* n = node(key);
  if (!n) return fallback;
  auto v = n->value_exact<bool>();
  if (!v) fail(key, fmt::format("expected true or false, got {}", type_name(*n)));
  return *v;
}

std::string ConfigTable::get_string(std::string_view key, const std::string& fallback) const {
  const toml::node* n = node(key);
  if (!n) return fallback;
  auto v = n->value_exact<std::string>();
  if (!v) fail(key, fmt::format("expected a string, got {}", type_name(*n)));
  return *v;
}

std::string ConfigTable::require_string(std::string_view key) const {
  if (!has(key)) fail_missing(key, "is");
  return get_string(key, "");
}

bool ConfigTable::is_string(std::string_view key) const {
  const toml::node* n = node(key);
  return n && n->is_string();
}
bool ConfigTable::is_table(std::string_view key) const {
  const toml::node* n = node(key);
  return n && n->is_table();
}
bool ConfigTable::is_array(std::string_view key) const {
  const toml::node* n = node(key);
  return n && n->is_array();
}

std::vector<double> ConfigTable::get_doubles(std::string_view key) const {
  const toml::node* n = node(key);
  std::vector<double> out;
  if (!n) return out;
  const toml::array* arr = n->as_array();
  if (!arr) fail(key, fmt::format("expected an array of numbers, got {}", type_name(*n)));
  for (const auto& e : *arr) {
    auto v = as_number(e);
    if (!v) fail(key, fmt::format("array element is {}, expected a number", type_name(e)));
    if (!std::isfinite(*v)) fail(key, "array elements must be finite");
    out.push_back(*v);
  }
  return out;
}

std::vector<std::string> ConfigTable::get_strings(std::string_view key) const {
  std::vector<std::string> out;
  for (const auto& e : get_numbers_or_strings(key)) {
    if (!std::holds_alternative<std::string>(e)) fail(key, "array element is a number, expected a string");
    out.push_back(std::get<std::string>(e));
  }
  return out;
}

std::vector<std::variant<double, std::string>> ConfigTable::get_numbers_or_strings(std::string_view key) const {
  const toml::node* n = node(key);
  std::vector<std::variant<double, std::string>> out;
  if (!n) return out;
  const toml::array* arr = n->as_array();
  if (!arr) fail(key, fmt::format("expected an array, got {}", type_name(*n)));
  for (const auto& e : *arr) {
    if (auto s = e.value_exact<std::string>()) {
      out.emplace_back(*s);
      continue;
    }
    auto v = as_number(e);
    if (!v) fail(key, fmt::format("array element is {}, expected a number or a string", type_name(e)));
    if (!std::isfinite(*v)) fail(key, "array elements must be finite");
    out.emplace_back(*v);
  }
  return out;
}

std::vector<std::vector<double>> ConfigTable::get_double_rows(std::string_view key,
                                                             std::size_t columns) const {
  const toml::node* n = node(key);
  std::vector<std::vector<double>> out;
  if (!n) return out;
  const toml::array* arr = n->as_array();
  if (!arr) fail(key, fmt::format("expected an array of arrays of numbers, got {}", type_name(*n)));
  for (const auto& row : *arr) {
    const toml::array* r = row.as_array();
    if (!r) fail(key, fmt::format("row is {}, expected an array of numbers", type_name(row)));
    std::vector<double> vals;
    for (const auto& e : *r) {
      auto v = as_number(e);
      if (!v || !std::isfinite(*v)) fail(key, "rows must contain finite numbers only");
      vals.push_back(*v);
    }
    if (columns && vals.size() != columns) {
      fail(key, fmt::format("row {} has {} numbers, expected {}", out.size() + 1, vals.size(), columns));
    }
    out.push_back(std::move(vals));
  }
  return out;
}

Vec3 ConfigTable::get_vec3(std::string_view key, const Vec3& fallback) const {
  if (!has(key)) return fallback;
  auto v = get_doubles(key);
  if (v.size() != 3) fail(key, fmt::format("expected 3 numbers [x, y, z], got {}", v.size()));
  return Vec3(v[0], v[1], v[2]);
}

Vec3 ConfigTable::require_vec3(std::string_view key) const {
  if (!has(key)) fail_missing(key, "is");
  return get_vec3(key, Vec3::Zero());
}

std::optional<ConfigTable> ConfigTable::table(std::string_view key) const {
  const toml::node* n = node(key);
  if (!n) return std::nullopt;
  if (!n->as_table()) fail(key, fmt::format("expected a table, got {}", type_name(*n)));
  // The table of each layer that has one, down to a layer where the key is something else.
  std::vector<ConfigLayer> sub;
  for (const ConfigLayer& l : layers_) {
    const toml::node* m = l.table->get(key);
    if (!m) continue;
    const toml::table* t = m->as_table();
    if (!t) break;
    sub.push_back({t, l.file});
  }
  return ConfigTable(std::move(sub), path_.empty() ? std::string(key) : path_ + "." + std::string(key));
}

ConfigTable ConfigTable::require_table(std::string_view key) const {
  auto t = table(key);
  if (!t) fail_missing(key, "section is");
  return *t;
}

std::vector<ConfigTable> ConfigTable::table_array(std::string_view key) const {
  const toml::node* n = node(key);
  std::vector<ConfigTable> out;
  if (!n) return out;
  if (n->as_table()) {
    out.push_back(*table(key));
    return out;
  }
  // An array of tables is taken whole from the layer that holds it.
  const std::shared_ptr<const std::string>& file = layer_of(key)->file;
  const toml::array* arr = n->as_array();
  if (!arr) fail(key, fmt::format("expected [[{}]] tables, got {}", key, type_name(*n)));
  int i = 0;
  for (const auto& e : *arr) {
    const toml::table* t = e.as_table();
    if (!t) fail(key, "every element must be a table");
    out.emplace_back(t, file,
                     fmt::format("{}{}[{}]", path_.empty() ? "" : path_ + ".", key, i++));
  }
  return out;
}

double ConfigTable::get_positive(std::string_view key, double fallback) const {
  const double v = get_double(key, fallback);
  if (has(key) && !(v > 0.0)) fail(key, fmt::format("must be > 0, got {}", v));
  return v;
}

double ConfigTable::require_positive(std::string_view key) const {
  if (!has(key)) fail_missing(key, "is");
  return get_positive(key, 1.0);
}

double ConfigTable::get_in_range(std::string_view key, double fallback, double lo, double hi,
                                 bool lo_open, bool hi_open) const {
  const double v = get_double(key, fallback);
  if (!has(key)) return v;
  const bool ok_lo = lo_open ? v > lo : v >= lo;
  const bool ok_hi = hi_open ? v < hi : v <= hi;
  if (!ok_lo || !ok_hi) {
    fail(key, fmt::format("must be in {}{}, {}{}, got {}", lo_open ? "(" : "[", lo, hi,
                          hi_open ? ")" : "]", v));
  }
  return v;
}

void ConfigTable::accept(std::string_view key) const { known_->insert(std::string(key)); }

void ConfigTable::fail_missing(std::string_view key, const char* what) const {
  std::vector<std::string> unread;
  for (const std::string& k : keys()) {
    if (!known_->count(k)) unread.push_back(k);
  }
  const std::string near = closest_match(key, unread);
  if (near.empty()) fail(key, fmt::format("{} required but missing", what));
  fail(key, fmt::format("{} required but missing (this table has '{}': a misspelling of '{}'?)", what, near, key));
}

void ConfigTable::finish() const {
  std::vector<std::string> known(known_->begin(), known_->end());
  for (const std::string& key : keys()) {
    if (known_->count(key)) continue;
    const std::string hint = closest_match(key, known);
    fail(key, hint.empty() ? std::string("unknown key")
                           : fmt::format("unknown key (did you mean '{}'?)", hint));
  }
}

ConfigDocument::ConfigDocument(ConfigDocument&&) noexcept = default;
ConfigDocument& ConfigDocument::operator=(ConfigDocument&&) noexcept = default;
ConfigDocument::~ConfigDocument() = default;


namespace {

std::string read_text(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw IoError(fmt::format("{}: cannot open config file", path));
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::unique_ptr<toml::table> parse_toml(const std::string& text, const std::string& name) {
  try {
    return std::make_unique<toml::table>(toml::parse(text, name));
  } catch (const toml::parse_error& e) {
    throw Error(fmt::format("{}:{}:{}: TOML syntax error: {}", name, e.source().begin.line,
                            e.source().begin.column, e.description()));
  }
}

// b's keys merged into a: a key of b's replaces a's unless both are tables, which merge.
void merge_into(toml::table& a, const toml::table& b) {
  for (const auto& [k, v] : b) {
    toml::node* mine = a.get(k.str());
    if (mine && mine->is_table() && v.is_table()) {
      merge_into(*mine->as_table(), *v.as_table());
    } else {
      a.insert_or_assign(k, v);
    }
  }
}

// The key a config names its base with.
constexpr const char* kExtends = "extends";

}  // namespace

ConfigDocument ConfigDocument::load(const std::string& path, std::vector<std::string>& chain) {
  namespace fs = std::filesystem;
  const std::string text = read_text(path);
  ConfigDocument doc;
  auto name = std::make_shared<const std::string>(path);
  doc.tables_.push_back(parse_toml(text, path));
  doc.names_.push_back(name);
  doc.files_.push_back(path);
  std::string hashed = text;
  const toml::table& top = *doc.tables_.front();
  if (const toml::node* e = top.get(kExtends)) {
    ConfigTable own(&top, name, "");
    if (!e->is_string()) own.fail(kExtends, "must be the path of the base config, a string");
    const std::string base = own.get_path(kExtends);
    if (base.empty()) own.fail(kExtends, "must name a base config file");
    const std::string canonical = fs::weakly_canonical(base).string();
    chain.push_back(fs::weakly_canonical(path).string());
    if (std::find(chain.begin(), chain.end(), canonical) != chain.end()) {
      own.fail(kExtends, fmt::format("'{}' extends a config that extends it: the chain {} comes back to {}", base,
                                     fmt::join(chain, " -> "), canonical));
    }
    if (!fs::is_regular_file(base)) own.fail(kExtends, fmt::format("the base config '{}' does not exist", base));
    ConfigDocument parent = load(base, chain);
    chain.pop_back();
    for (std::size_t i = 0; i < parent.tables_.size(); ++i) {
      doc.tables_.push_back(std::move(parent.tables_[i]));
      doc.names_.push_back(parent.names_[i]);
      doc.files_.push_back(parent.files_[i]);
    }
    hashed += parent.hashed_text_;
  }
  doc.hashed_text_ = hashed;
  std::vector<ConfigLayer> layers;
  for (std::size_t i = 0; i < doc.tables_.size(); ++i) layers.push_back({doc.tables_[i].get(), doc.names_[i]});
  doc.root_ = std::make_unique<ConfigTable>(std::move(layers), "");
  doc.root_->accept(kExtends);
  doc.directory_ = fs::absolute(path).parent_path().string();
  doc.hash_ = fnv1a64_hex(hashed.data(), hashed.size());
  return doc;
}

ConfigDocument ConfigDocument::from_file(const std::string& path) {
  std::vector<std::string> chain;
  return load(path, chain);
}

ConfigDocument ConfigDocument::from_string(const std::string& text, const std::string& name) {
  ConfigDocument doc;
  auto shared = std::make_shared<const std::string>(name);
  doc.tables_.push_back(parse_toml(text, name));
  doc.names_.push_back(shared);
  doc.files_.push_back(name);
  if (doc.tables_.front()->get(kExtends)) {
    ConfigTable(doc.tables_.front().get(), shared, "")
        .fail(kExtends, "a config given as text cannot extend a base: load it from its file");
  }
  doc.root_ = std::make_unique<ConfigTable>(doc.tables_.front().get(), shared, "");
  doc.directory_ = std::filesystem::current_path().string();
  doc.hashed_text_ = text;
  doc.hash_ = fnv1a64_hex(text.data(), text.size());
  return doc;
}

std::string ConfigDocument::resolved_toml() const {
  toml::table merged;
  for (auto it = tables_.rbegin(); it != tables_.rend(); ++it) merge_into(merged, **it);
  merged.erase(kExtends);
  // Floats with 15 significant digits, as a person writes them (17 would print 24.38 as
  // 24.379999999999999); a config's values are typed with fewer, so they read back the same.
  std::ostringstream out;
  out << toml::toml_formatter(merged, toml::toml_formatter::default_flags | toml::format_flags::relaxed_float_precision)
      << '\n';
  return out.str();
}

}  // namespace helica
