#include "scaling/design_file.hpp"

#include <cctype>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <toml++/toml.h>

#include <fmt/format.h>

#include "core/error.hpp"
#include "core/units.hpp"
#include "geometry/body_kind.hpp"
#include "io/config.hpp"
#include "io/config_sections.hpp"
#include "materials/gravity.hpp"
#include "scaling/tables.hpp"
#include "scaling/vehicle.hpp"

namespace helica::scaling {

namespace {

std::string read_text(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw IoError(fmt::format("{}: cannot open config file", path));
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

void add_length(Design& d, const char* key, double v) {
  if (v > 0.0) d.lengths.push_back({key, v});
}

std::string ratio_tag(double v) { return fmt::format("{:.4g}", v); }

Design design_of_screw(const ScrewParams& s) {
  Design d;
  d.kind = VehicleKind::screw;
  d.lengths.push_back({"pitch", s.pitch});
  add_length(d, "outer_radius", s.outer_radius);
  add_length(d, "inner_radius", s.inner_radius);
  add_length(d, "blade_thickness", s.blade_thickness);
  add_length(d, "nose_cone_length", s.nose_cone_length);
  add_length(d, "nose_cone_radius", s.nose_cone_radius);
  d.span = s.length;
  d.shape.emplace_back("blades", std::to_string(s.blades));
  d.shape.emplace_back("handedness", s.right_handed ? "right" : "left");
  d.shape.emplace_back("hub", s.hub ? "true" : "false");
  return d;
}

Design design_of_wheel(const WheelParams& w) {
  Design d;
  d.kind = VehicleKind::wheel;
  d.lengths.push_back({"diameter", w.diameter});
  d.span = w.width;
  d.shape.emplace_back("grousers", to_string(w.grousers));
  if (w.grousers != GrouserType::none) {
    add_length(d, "grouser_height", w.grouser_height);
    add_length(d, "grouser_thickness", w.grouser_thickness);
    d.shape.emplace_back("grouser_count", std::to_string(w.grouser_count));
  }
  if (w.grousers == GrouserType::bihelix) {
    // Axial proportions and the wrap angle define the bihelix shape across the width.
    d.shape.emplace_back("bihelix_band_width/width", ratio_tag(w.bihelix_band_width / w.width));
    d.shape.emplace_back("bihelix wrap (deg)", ratio_tag(rad_to_deg(bihelix_wrap_rad(w))));
  }
  return d;
}

std::string stem_of(const std::string& path) { return std::filesystem::path(path).stem().string(); }

}  // namespace

std::string gravity_label(double g) {
  for (const auto& name : gravity_preset_names()) {
    if (std::abs(*gravity_preset(name) - g) <= 1e-12 * g) return name;
  }
  return fmt::format("{}", g);
}

DesignSource parse_design_config(const std::string& text, const std::string& path) {
  const ConfigDocument doc = ConfigDocument::from_string(text, path);
  const ConfigTable& root = doc.root();
  check_top_level(root);
  const char* const screw = body_kind_name(BodyKind::screw);
  const char* const wheel = body_kind_name(BodyKind::wheel);
  const bool has_screw = root.has(screw), has_wheel = root.has(wheel);
  if (has_screw == has_wheel) {
    root.fail("", has_screw ? "has both [screw] and [wheel]: a scaling design is one body"
                            : "a scaling design needs a [screw] or a [wheel] section");
  }
  DesignSource src;
  src.origin = path;
  src.text = text;
  std::string name;
  if (has_screw) {
    src.screw = read_screw(root.require_table(screw));
    src.design = design_of_screw(*src.screw);
    name = src.screw->name;
  } else {
    src.wheel = read_wheel(root.require_table(wheel));
    src.design = design_of_wheel(*src.wheel);
    name = src.wheel->name;
  }
  double g = 9.81;
  if (auto env = root.table("environment")) {
    g = gravity_from_config(*env).norm();
    env->finish();
    if (!(g > 0.0)) env->fail("gravity", "the scaling laws need gravity > 0");
  }
  src.design.gravity = g;
  const VehicleSpec v = read_scaling_vehicle(root.require_table("vehicle"));
  src.design.mass = v.mass;
  src.design.omega = v.omega;
  if (name.empty()) name = v.name;
  if (auto sc = root.table("scaling")) {
    if (sc->has("bulk_density")) src.design.bulk_density = sc->require_positive("bulk_density");
    sc->finish();
  }
  src.design.name = name.empty() ? stem_of(path) : name;
  try {
    validate(src.design);
  } catch (const Error& e) {
    throw Error(fmt::format("{}: {}", path, e.what()));
  }
  return src;
}

DesignSource read_design_config(const std::string& path) { return parse_design_config(read_text(path), path); }

std::vector<DesignSource> read_design_ref(const std::string& ref, double table_gravity) {
  const auto colon = ref.rfind(':');
  const std::string file = colon == std::string::npos ? ref : ref.substr(0, colon);
  const bool csv = file.size() > 4 && file.substr(file.size() - 4) == ".csv";
  if (!csv) {
    if (colon != std::string::npos && ref.size() > 4 && ref.substr(ref.size() - 4) != "toml") {
      throw Error(fmt::format("{}: a design is a config file (.toml) or TABLE.csv:NAME", ref));
    }
    return {read_design_config(ref)};
  }
  if (colon == std::string::npos || colon + 1 == ref.size()) {
    throw Error(fmt::format("{}: name the design in the table as {}:NAME", ref, file));
  }
  const auto table = read_design_table(file, table_gravity);
  std::vector<DesignSource> out;
  for (auto& d : find_designs(table, ref.substr(colon + 1), file)) {
    DesignSource s;
    s.origin = file + ":" + d.name;
    s.design = d;
    out.push_back(std::move(s));
  }
  return out;
}

ScrewParams scale_screw(const ScrewParams& b, const Scalars& sc, const std::string& name) {
  const double k = factor(sc, exponents::length), ks = factor(sc, exponents::span);
  ScrewParams s = b;
  s.name = name;
  s.pitch *= k;
  s.outer_radius *= k;
  s.inner_radius *= k;
  s.blade_thickness *= k;
  s.nose_cone_length *= k;
  s.nose_cone_radius *= k;
  s.length *= ks;
  return s;
}

WheelParams scale_wheel(const WheelParams& b, const Scalars& sc, const std::string& name) {
  const double k = factor(sc, exponents::length), ks = factor(sc, exponents::span);
  WheelParams w = b;
  w.name = name;
  w.diameter *= k;
  w.grouser_height *= k;
  w.grouser_thickness *= k;
  w.width *= ks;
  if (b.grousers == GrouserType::bihelix) {
    w.bihelix_band_width *= ks;
    // Same wrap angle: the winding's rim arc scales with the radius, its axial run with the width.
    const double arc = bihelix_wrap_rad(b) * w.radius();
    const double axial = 0.5 * (w.width - w.bihelix_band_width);
    w.bihelix_blade_length = 2.0 * std::sqrt(arc * arc + axial * axial);
  }
  return w;
}

namespace {

// Writes the sections the scaling owns with short, exact-enough numbers (12 significant digits,
// so 0.075 * 1.2 is written 0.09 and not 0.09000000000000001).
class TomlText {
 public:
  void section(const std::string& name) { out_ += fmt::format("\n[{}]\n", name); }
  void key(const std::string& k, double v) { out_ += fmt::format("{} = {}\n", k, number(v)); }
  void key(const std::string& k, int v) { out_ += fmt::format("{} = {}\n", k, v); }
  void key(const std::string& k, bool v) { out_ += fmt::format("{} = {}\n", k, v ? "true" : "false"); }
  void key(const std::string& k, const std::string& v) { out_ += fmt::format("{} = {}\n", k, quoted(v)); }
  void key(const std::string& k, const char* v) { key(k, std::string(v)); }
  void key(const std::string& k, const std::vector<double>& v) {
    std::vector<std::string> items;
    for (double x : v) items.push_back(number(x));
    out_ += fmt::format("{} = [{}]\n", k, fmt::join(items, ", "));
  }
  const std::string& text() const { return out_; }

  static std::string number(double v) {
    std::string t = fmt::format("{}", std::stod(fmt::format("{:.12g}", v)));
    if (t.find_first_of(".eEn") == std::string::npos) t += ".0";
    return t;
  }
  static std::string quoted(const std::string& v) {
    std::string q = "\"";
    for (char c : v) {
      if (c == '"' || c == '\\') q += '\\';
      q += c;
    }
    return q + "\"";
  }

 private:
  std::string out_;
};

const char* const kOwned[] = {"environment", "vehicle", "screw", "wheel"};
bool owned(const std::string& section) {
  for (const char* o : kOwned) {
    if (section == o) return true;
  }
  return false;
}

// Top-level section of a header line ("[medium.components]" -> "medium"), or "" if the line is
// not a table header.
std::string header_section(const std::string& line) {
  std::size_t i = line.find_first_not_of(" \t");
  if (i == std::string::npos || line[i] != '[') return "";
  std::size_t j = i;
  while (j < line.size() && line[j] == '[') ++j;
  std::size_t k = j;
  while (k < line.size() && (std::isalnum(static_cast<unsigned char>(line[k])) || line[k] == '_' || line[k] == '-')) ++k;
  if (k == j) return "";
  std::size_t e = line.find(']', k);
  if (e == std::string::npos) return "";
  for (std::size_t m = k; m < e; ++m) {
    if (!(std::isalnum(static_cast<unsigned char>(line[m])) || std::strchr("_-. \t\"'", line[m]))) return "";
  }
  return line.substr(j, k - j);
}

}  // namespace

std::string companion_config(const DesignSource& base, const Design& comp, const Scalars& sc,
                             const std::vector<std::string>& header, const std::string& grousers) {
  TomlText own;
  own.section("environment");
  const std::string glabel = gravity_label(comp.gravity);
  if (gravity_preset(glabel)) own.key("gravity", glabel);
  else own.key("gravity", comp.gravity);

  own.section("vehicle");
  if (comp.mass) own.key("mass", *comp.mass);
  own.key("rpm", rad_s_to_rpm(comp.omega));

  if (comp.kind == VehicleKind::screw) {
    own.section("screw");
    if (base.screw) {
      const ScrewParams s = scale_screw(*base.screw, sc, comp.name);
      if (auto p = check_screw(s)) {
        throw Error(fmt::format("companion screw '{}': {}: {}", comp.name, p->key, p->reason));
      }
      own.key("name", s.name);
      own.key("pitch", s.pitch);
      own.key("outer_radius", s.outer_radius);
      own.key("inner_radius", s.inner_radius);
      own.key("length", s.length);
      own.key("blades", s.blades);
      own.key("blade_thickness", s.blade_thickness);
      own.key("handedness", s.right_handed ? "right" : "left");
      own.key("hub", s.hub);
      own.key("nose_cone_length", s.nose_cone_length);
      own.key("nose_cone_radius", s.nose_cone_radius);
      own.key("segments_per_turn", s.segments_per_turn);
      own.key("radial_segments", s.radial_segments);
    } else {
      own.key("name", comp.name);
      for (const auto& l : comp.lengths) own.key(l.key, l.value);
      own.key("length", *comp.span);
      for (const auto& [k, v] : comp.shape) {
        if (k == "blades") own.key("blades", std::stoi(v));
      }
    }
  } else {
    own.section("wheel");
    if (base.wheel) {
      const WheelParams w = scale_wheel(*base.wheel, sc, comp.name);
      if (auto p = check_wheel(w)) throw Error(fmt::format("companion wheel '{}': {}: {}", comp.name, p->key, p->reason));
      own.key("name", w.name);
      own.key("diameter", w.diameter);
      own.key("width", w.width);
      own.key("grousers", to_string(w.grousers));
      own.key("circumferential_segments", w.circumferential_segments);
      if (w.grousers != GrouserType::none) {
        own.key("grouser_count", w.grouser_count);
        own.key("grouser_height", w.grouser_height);
        own.key("grouser_thickness", w.grouser_thickness);
      }
      if (w.grousers == GrouserType::bihelix) {
        own.key("bihelix_band_width", w.bihelix_band_width);
        own.key("bihelix_blade_length", w.bihelix_blade_length);
      }
    } else {
      const auto h = length_of(comp, "grouser_height");
      if (grousers != "none" && grousers != "straight" && grousers != "bihelix") {
        throw Error(fmt::format("{}: the table does not say which grousers the wheel has: choose \"none\", "
                                "\"straight\" or \"bihelix\" (--grousers)",
                                base.origin));
      }
      if ((grousers == "none") == h.has_value()) {
        throw Error(fmt::format("{}: grousers = \"{}\" but the table {} a grouser height", base.origin, grousers,
                                h ? "gives" : "does not give"));
      }
      own.key("name", comp.name);
      own.key("diameter", comp.lengths.front().value);
      own.key("width", *comp.span);
      own.key("grousers", grousers);
      if (h) own.key("grouser_height", *h);
    }
  }

  // Every other section is copied as written, comments included. Leading comments describe the
  // base and are dropped; so are the owned sections, which are rewritten above.
  std::string kept, preamble;
  bool in_owned = false, seen_header = false;
  std::stringstream in(base.text);
  std::string line;
  while (std::getline(in, line)) {
    const std::string sec = header_section(line);
    if (!sec.empty()) {
      seen_header = true;
      in_owned = owned(sec);
    }
    if (!seen_header) {
      const auto f = line.find_first_not_of(" \t");
      if (f != std::string::npos && line[f] != '#') preamble += line + "\n";
      continue;
    }
    if (!in_owned) kept += line + "\n";
  }
  std::string out;
  for (const auto& h : header) out += "# " + h + "\n";
  out += preamble + own.text() + (kept.empty() ? "" : "\n" + kept);

  // The text copy must mean what the base meant; if the line-based split was fooled (a header
  // inside a multi-line string, dotted keys at top level), write the whole document with toml++.
  if (!base.text.empty()) {
    bool same = false;
    try {
      const toml::table a = toml::parse(std::string_view(base.text), std::string_view(base.origin));
      const auto others = [](toml::table t) {
        for (const char* o : kOwned) t.erase(o);
        std::stringstream ss;
        ss << toml::toml_formatter(t);
        return ss.str();
      };
      try {
        same = others(a) == others(toml::parse(std::string_view(out), std::string_view("companion")));
      } catch (const toml::parse_error&) {
        same = false;
      }
      for (const char* o : kOwned) {
        if (a.contains(o) && !a.get(o)->is_table()) same = false;
      }
      if (!same) {
        toml::table merged = a;
        const toml::table mine = toml::parse(std::string_view(own.text()), std::string_view("companion"));
        for (const char* o : kOwned) {
          merged.erase(o);
          if (mine.contains(o)) merged.insert(o, *mine.get(o));
        }
        std::stringstream ss;
        for (const auto& h : header) ss << "# " << h << "\n";
        ss << toml::toml_formatter(merged) << "\n";
        out = ss.str();
      }
    } catch (const toml::parse_error& e) {
      throw Error(fmt::format("{}: TOML syntax error: {}", base.origin, e.description()));
    }
  }
  return out;
}

}  // namespace helica::scaling
