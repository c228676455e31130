// What a DemWorld asks of the domain decomposition when it holds one rank's brick of a larger
// system (src/domain): agreed rebuilds, grain migration and ghosts, and the sums over ranks.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include "dem/body_loads.hpp"
#include "dem/state.hpp"

namespace helica {

// Every call is collective: every rank's world makes it at the same point of the same step.
// A world with a subdomain keeps its owned grains first (bodies [0, owned)) and the ghosts,
// copies of other ranks' grains within contact range, after them.
class DemSubdomain {
 public:
  virtual ~DemSubdomain() = default;
  // The bitwise or of every rank's flags (a rebuild wanted anywhere, a mesh moved too far).
  virtual unsigned any(unsigned mine) = 0;
  // At an agreed rebuild, after the drift: owned grains whose centre left the brick go to the
  // rank that owns their place (with the contact histories of their spheres), the ghosts are
  // chosen again, and `state` is replaced by the owned grains then the ghosts, its neighbour
  // list holding the carried histories in the new order (valid, to be rebuilt at once).
  // Returns the number of owned grains.
  virtual std::size_t migrate(DemState& state, std::size_t owned) = 0;
  // At every other step, after the drift: the ghosts' positions, orientations, velocities and
  // sphere positions from their owners.
  virtual void refresh_ghosts(DemState& state, std::size_t owned) = 0;
  // Each accumulator holds this rank's sums of one mesh body; afterwards every rank holds the
  // sums over all ranks, added in rank order.
  virtual void sum_body_loads(std::vector<BodyLoadAccumulator>& loads) = 0;
  // The lowest rank's non-empty message, on every rank ("" when every rank passes "").
  virtual std::string first_error(const std::string& mine) = 0;
};

}  // namespace helica
