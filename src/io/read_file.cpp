#include "io/read_file.hpp"

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>

#include <fmt/format.h>

#include "core/error.hpp"

namespace helica {

std::string read_regular_file(const std::string& path, std::string_view what, std::uint64_t max_bytes) {
  namespace fs = std::filesystem;
  std::error_code ec;
  const fs::file_status st = fs::status(path, ec);
  if (ec || !fs::exists(st)) throw IoError(fmt::format("{}: cannot open (expected {}): no such file", path, what));
  if (fs::is_directory(st)) throw Error(fmt::format("{}: is a folder; expected {}", path, what));
  if (!fs::is_regular_file(st)) throw Error(fmt::format("{}: is not a regular file (a device or a pipe); expected {}", path, what));
  const std::uintmax_t size = fs::file_size(path, ec);
  if (ec) throw IoError(fmt::format("{}: cannot read its size: {}", path, ec.message()));
  if (size > max_bytes) {
    throw Error(fmt::format("{}: {} bytes is more than {} may hold here ({} bytes)", path, size, what, max_bytes));
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) throw IoError(fmt::format("{}: cannot open: {}", path, std::strerror(errno)));
  std::string bytes(static_cast<std::size_t>(size), '\0');
  if (!in.read(bytes.data(), static_cast<std::streamsize>(size))) {
    throw IoError(fmt::format("{}: cannot read ({} bytes expected)", path, size));
  }
  return bytes;
}

}  // namespace helica
