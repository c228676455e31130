// Jobs over several MPI ranks: a step run on every rank (or on rank 0 alone, for the files only
// it writes) whose failure every rank learns, so that none waits at an exchange for one that stopped.
#pragma once

#include <string>

#include "core/error.hpp"
#include "parallel/ranks.hpp"

namespace helica {

// Runs f on every rank (or on rank 0 alone: files only it writes) and shares how it ended, so
// that no rank waits at the next exchange for one that stopped: every rank throws the first
// failing rank's error, of the same kind.
template <class F>
void agreed(const Ranks* ranks, bool root_only, F&& f) {
  if (!ranks) {
    f();
    return;
  }
  char kind = 0;
  std::string what;
  if (!root_only || ranks->root()) {
    try {
      f();
    } catch (const IoError& e) {
      kind = 'i', what = e.what();
    } catch (const Error& e) {
      kind = 'e', what = e.what();
    } catch (const SimulationError& e) {
      kind = 's', what = e.what();
    }
  }
  for (const std::string& piece : ranks->all_gather(kind ? std::string(1, kind) + what : std::string())) {
    if (piece.empty()) continue;
    const std::string message = piece.substr(1);
    if (piece[0] == 'i') throw IoError(message);
    if (piece[0] == 's') throw SimulationError(message);
    throw Error(message);
  }
}

}  // namespace helica
