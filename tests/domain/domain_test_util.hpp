// Beds for the domain decomposition tests: a poured (unsettled) bed built the same way on every
// rank, and the largest difference between two states' grains, matched by id.
#pragma once

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "dem/bed.hpp"
#include "dem/setup.hpp"
#include "dem/world.hpp"
#include "io/config.hpp"

namespace helica::test {

// Grains of `shape` poured into a `length` x 1.6 cm box for a few milliseconds: moving, colliding,
// with walls (about 300 grains per 1.6 cm of length).
inline DemSetup pour_setup(double length, const std::string& shape = "bisphere", int threads = 1) {
  const std::string cfg = R"(
[medium]
material = "glass_beads"
shape = ")" + shape + "\"\n" + (shape == "bisphere" ? "aspect_ratio = 1.1\n" : "") + R"(
diameter = 0.002
size_sd = 0.0001
[container]
type = "box"
max = [)" + std::to_string(length) + R"(, 0.016, 0.05]
material = "abs"
[bed]
fill_height = 0.01
settle_time_max = 0.002
settle_drag_rate = 30.0
[simulation]
threads = )" + std::to_string(threads) + "\n";
  return read_dem_setup(ConfigDocument::from_string(cfg, "pour.toml"));
}

inline DemState poured_state(const DemSetup& setup) {
  DemWorld w(setup.model);
  build_bed(w, setup);
  return w.state();
}

struct StateDifference {
  bool same_grains = false;  // the same ids, the same count
  double position = 0;       // largest |x_a - x_b| over grains, m
  double velocity = 0;       // largest |v_a - v_b|, m/s
};

inline StateDifference difference(const DemState& a, const DemState& b) {
  StateDifference d;
  auto order = [](const DemState& s) {
    std::vector<std::size_t> o(s.body_count());
    for (std::size_t i = 0; i < o.size(); ++i) o[i] = i;
    std::sort(o.begin(), o.end(), [&](std::size_t x, std::size_t y) { return s.body_id[x] < s.body_id[y]; });
    return o;
  };
  const auto oa = order(a), ob = order(b);
  d.same_grains = oa.size() == ob.size();
  for (std::size_t k = 0; d.same_grains && k < oa.size(); ++k) {
    if (a.body_id[oa[k]] != b.body_id[ob[k]]) {
      d.same_grains = false;
      break;
    }
    d.position = std::max(d.position, (a.body_x[oa[k]] - b.body_x[ob[k]]).norm());
    d.velocity = std::max(d.velocity, (a.body_v[oa[k]] - b.body_v[ob[k]]).norm());
  }
  return d;
}

}  // namespace helica::test
