#include "io/config_sections.hpp"

#include "io/config.hpp"

namespace helica {

const std::vector<std::string>& top_level_sections() {
  static const std::vector<std::string> sections = {
      "environment", "medium",  "materials", "interactions", "screw", "wheel",
      "mesh",        "pose",    "motion",    "vehicle",      "simulation", "bed",
      "container",   "output",  "rft",       "study",        "scaling", "bodies",
      "analysis",    "sweep"};
  return sections;
}

void check_top_level(const ConfigTable& root) {
  for (const auto& s : top_level_sections()) root.accept(s);
  root.finish();
}

}  // namespace helica
