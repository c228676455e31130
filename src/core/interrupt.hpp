// A request to stop, from SIGTERM (what Slurm sends before its wall-time kill) or SIGINT
// (Ctrl-C): runs end at the next step they can checkpoint, sweeps and studies after that run.
#pragma once

#include <stdexcept>
#include <string>

namespace helica {

// Installs the handlers (the helica program does, at start; a library user may). A second
// signal ends the process at once, as without the handlers.
void install_interrupt_handlers();

// Whether a signal asked to stop; cheap enough to ask between steps. The one process-wide
// flag there is: a signal handler can reach nothing else.
bool interrupt_requested();

// Thrown by a sweep or study that stopped between runs on such a request.
class Interrupted : public std::runtime_error {
 public:
  explicit Interrupted(const std::string& what) : std::runtime_error(what) {}
};

}  // namespace helica
