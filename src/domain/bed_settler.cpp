#include "domain/bed_settler.hpp"

#include <string>

#include "dem/checkpoint.hpp"

namespace helica {

void DistributedBedSettler::begin(DemWorld& world) {
  parted_ = std::make_unique<DistributedWorld>(ranks_, world.model(), world.state());
}

void DistributedBedSettler::end(DemWorld& world) {
  std::string bytes;
  {
    const DemState whole = parted_->gathered_state();
    if (ranks_.root()) bytes = serialize_state(whole);
  }
  parted_.reset();
  ranks_.broadcast(bytes);
  world.set_state(deserialize_state(bytes, "the bed's grains gathered from the ranks"));
}

}  // namespace helica
