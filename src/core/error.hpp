// Error types for user-facing failures, one per kind of failure and exit code: bad input (a
// config, a file, an option), a file that cannot be read or written, a run that became invalid.
// The message always names what failed (file, key, particle) and why.
#pragma once

#include <stdexcept>
#include <string>

namespace helica {

// Bad input: a config value, an option, a file's content.
class Error : public std::runtime_error {
 public:
  explicit Error(const std::string& what) : std::runtime_error(what) {}
};

// A file or folder that cannot be opened, read, written, renamed or locked; the message names
// the path and the operation. An Error, so that callers that report any bad input report it.
class IoError : public Error {
 public:
  explicit IoError(const std::string& what) : Error(what) {}
};

// The run became invalid (NaN, escape, excessive overlap); the message says which particle,
// where and when.
class SimulationError : public std::runtime_error {
 public:
  explicit SimulationError(const std::string& what) : std::runtime_error(what) {}
};

}  // namespace helica
