// What the command line may change about a run, bed, sweep or study job without touching its
// config: restart, thread count, duration, early stop, bed rebuild, progress lines.
#pragma once

namespace helica {

struct RunOptions {
  bool restart = false;       // continue from <output>/checkpoint.ckpt
  int threads_override = 0;   // > 0 replaces [simulation] threads
  double duration_override = -1;
  bool quiet = false;         // no progress lines
  bool rebuild_bed = false;   // ignore an existing bed file
  double stop_after = -1;     // > 0: stop after this much simulated time; --restart continues
};

}  // namespace helica
