// A bed settled over MPI ranks: each settling phase of the bed builder steps one system divided
// among the ranks, made from the world's grains and gathered back into the world on every rank.
#pragma once

#include <cstdint>
#include <memory>

#include "dem/bed.hpp"
#include "domain/distributed_world.hpp"
#include "parallel/ranks.hpp"

namespace helica {

class DistributedBedSettler final : public BedSettler {
 public:
  explicit DistributedBedSettler(const Ranks& ranks) : ranks_(ranks) {}

  // Collectives: every rank calls them in the same order, with the same world.
  void begin(DemWorld& world) override;
  void end(DemWorld& world) override;  // the gathered grains, the same bits on every rank
  void run(std::int64_t steps) override { parted_->run(steps); }
  DemStats stats() override { return parted_->stats(); }
  double time() const override { return parted_->time(); }
  std::int64_t step() const override { return parted_->step_count(); }
  void set_drag_rate(double rate) override { parted_->local_for_coupling().set_drag_rate(rate); }

 private:
  const Ranks& ranks_;
  std::unique_ptr<DistributedWorld> parted_;
};

}  // namespace helica
