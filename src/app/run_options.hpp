// What the command line may change about a run, bed, sweep or study job without touching its
// config: restart, thread count, duration, early stop, bed rebuild, progress lines.
#pragma once

namespace helica {

class Ranks;

struct RunOptions {
  bool restart = false;       // continue from <output>/checkpoint.ckpt
  int threads_override = 0;   // > 0 replaces [simulation] threads
  double duration_override = -1;
  bool quiet = false;         // no progress lines
  bool rebuild_bed = false;   // ignore an existing bed file
  double stop_after = -1;     // > 0: stop after this much simulated time; --restart continues
  // More than one: the run is one system divided among these MPI ranks (src/domain); rank 0
  // writes the files. Null or one rank: this process alone.
  const Ranks* ranks = nullptr;
};

}  // namespace helica
