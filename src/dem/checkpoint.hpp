// Versioned binary checkpoints of a DEM state (particles, clumps, contact history, time, RNG),
// written atomically with a checksum; corrupt, truncated or foreign files are refused.
#pragma once

#include <string>
#include <vector>

#include "dem/shape.hpp"
#include "dem/state.hpp"

namespace helica {

struct CheckpointData {
  DemState state;
  std::vector<ParticleShape> shapes;        // the shapes the state's body_shape indexes
  std::vector<std::string> material_names;  // the names sphere_material indexes
  std::string metadata_json;                // free-form: config hash, what produced it
  std::string coupling_state;               // opaque bytes of a co-simulator (multibody state)
  std::string job_state;                    // opaque bytes of the job that runs the world (its records)
};

// 2: mesh-body contact history; 3: co-simulated body poses and the coupler's state; 4: the grains
// kept active by their speed beyond the active region; 5: the job's state (a run's time series).
inline constexpr std::uint32_t kCheckpointVersion = 5;
inline constexpr std::uint32_t kOldestCheckpointVersion = 2;  // read, never written

void save_checkpoint(const std::string& path, const CheckpointData& data);
// The same file from a state that is not copied first (a run's own state, while it runs).
void save_checkpoint(const std::string& path, const DemState& state, const std::vector<ParticleShape>& shapes,
                     const std::vector<std::string>& material_names, const std::string& metadata_json,
                     const std::string& coupling_state, const std::string& job_state = {});
CheckpointData load_checkpoint(const std::string& path);
// The same from the file's bytes; path names it in errors.
CheckpointData parse_checkpoint(const std::string& file, const std::string& path);

// Serialised bytes of a state (for bit-identity tests and hashing).
std::string serialize_state(const DemState& state);
// The state back from those bytes (another process's, sent over MPI); `what` names them in errors.
DemState deserialize_state(const std::string& bytes, const std::string& what);

}  // namespace helica
