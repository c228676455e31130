// Materials (bulk elastic properties) and pair interactions (restitution, friction, rolling
// friction), with the study's presets and user definitions from config, all range-checked.
#pragma once

#include <map>
#include <optional>
#include <string>
#include <vector>

namespace helica {

class ConfigTable;

struct Material {
  std::string name;
  double density = 0.0;         // kg/m^3
  double youngs_modulus = 0.0;  // Pa (the simulation value; often reduced from the real one)
  double poisson_ratio = 0.0;   // in (-1, 0.5)
  double shear_modulus() const { return youngs_modulus / (2.0 * (1.0 + poisson_ratio)); }
};

struct Interaction {
  double restitution = 0.5;       // (0, 1]
  double friction = 0.5;          // sliding (static) friction coefficient, >= 0
  double rolling_friction = 0.0;  // dimensionless rolling resistance, >= 0
  // Cohesion energy density k of the simplified JKR model, J/m^3 (pull k x contact area);
  // used when [simulation] cohesion_model = "sjkr". >= 0.
  double cohesion_energy_density = 0.0;
};

// Throws helica::Error naming `context` when a value is outside its physical range.
void validate(const Material& m, const std::string& context);
void validate(const Interaction& i, const std::string& context);

// Materials by name and interactions by unordered pair of names.
class MaterialLibrary {
 public:
  // The presets of the study (glass_beads, bp1, abs and their pairs).
  static MaterialLibrary presets();

  void add(const Material& m);
  void set_interaction(const std::string& a, const std::string& b, const Interaction& i);
  bool has(const std::string& name) const { return materials_.count(name) > 0; }
  const Material& material(const std::string& name) const;
  // Explicit pair if given; otherwise an error that says which pair is missing.
  const Interaction& interaction(const std::string& a, const std::string& b) const;
  bool has_interaction(const std::string& a, const std::string& b) const;
  std::vector<std::string> names() const;

  // Reads [materials.<name>] tables (density, youngs_modulus, poisson_ratio, or preset = "...")
  // and [[interactions]] entries (pair = ["a", "b"], restitution, friction, rolling_friction).
  void read_config(const ConfigTable& root);

 private:
  static std::pair<std::string, std::string> key(const std::string& a, const std::string& b);
  std::map<std::string, Material> materials_;
  std::map<std::pair<std::string, std::string>, Interaction> interactions_;
};

}  // namespace helica
