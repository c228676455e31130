// The top-level sections a Helica config file may hold, one owner each, so that every
// command can reject a misspelled section while ignoring sections other commands use.
#pragma once

#include <string>
#include <vector>

namespace helica {

class ConfigTable;

// environment: gravity            medium: the granular medium (DEM grains, RFT zeta)
// materials / interactions: material library   screw / wheel / mesh: one body shape
// pose / motion: body placement and prescribed motion   vehicle: craft mass, speeds, layout
// simulation / bed / container / output: DEM run settings   rft: RFT settings   study: sweeps
// bodies: DEM mesh bodies   analysis: steady-state detection   sweep: `helica sweep` speeds
const std::vector<std::string>& top_level_sections();

// Marks every known section as accepted and rejects anything else at top level.
void check_top_level(const ConfigTable& root);

}  // namespace helica
