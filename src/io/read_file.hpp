// Reading a whole input file (an STL, a checkpoint, a bed) after checking that it is one: a
// folder, a device such as /dev/zero or a file larger than its kind allows is refused by name.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>

namespace helica {

// The bytes of the regular file at path; what names its kind in errors ("an STL file",
// "a checkpoint"). Throws helica::Error when path is not a regular file or holds more than
// max_bytes, helica::IoError when it cannot be opened or read.
std::string read_regular_file(const std::string& path, std::string_view what, std::uint64_t max_bytes);

}  // namespace helica
