// Helpers the tests of several subsystems share: the message of the helica::Error a call
// throws, and whether an atomic write left a temporary of a file behind.
#pragma once

#include <filesystem>
#include <functional>
#include <string>

#include "core/error.hpp"

namespace helica::testing_support {

// The message of the helica::Error that f throws; "" when it throws none.
inline std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

// An atomic write's temporary: a name that starts with the file's name and ends in .tmp,
// whatever host and process it names.
inline bool temporary_left_beside(const std::filesystem::path& file) {
  const std::filesystem::path dir = file.has_parent_path() ? file.parent_path() : std::filesystem::path(".");
  const std::string stem = file.filename().string() + ".";
  for (const auto& e : std::filesystem::directory_iterator(dir)) {
    const std::string name = e.path().filename().string();
    if (name.rfind(stem, 0) == 0 && name.size() > 4 && name.compare(name.size() - 4, 4, ".tmp") == 0) return true;
  }
  return false;
}

}  // namespace helica::testing_support
