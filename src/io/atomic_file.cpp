#include "io/atomic_file.hpp"

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <utility>

#include <fmt/format.h>

#include "core/error.hpp"

namespace helica {

void write_file_atomic(const std::string& path, std::string_view contents) {
  AtomicFileWriter file(path);
  file.write(contents.data(), contents.size());
  file.commit();
}

AtomicFileWriter::AtomicFileWriter(std::string path) : path_(std::move(path)), tmp_(path_ + ".tmp") {
  namespace fs = std::filesystem;
  const fs::path target(path_);
  if (target.has_parent_path()) fs::create_directories(target.parent_path());
  out_.open(tmp_, std::ios::binary | std::ios::trunc);
  if (!out_) throw Error(fmt::format("{}: cannot open for writing", tmp_));
}

AtomicFileWriter::~AtomicFileWriter() {
  if (committed_) return;
  out_.close();
  std::error_code ec;
  std::filesystem::remove(tmp_, ec);  // best effort: the error that got here is what matters
}

void AtomicFileWriter::write(const void* data, std::size_t size) {
  out_.write(static_cast<const char*>(data), static_cast<std::streamsize>(size));
}

void AtomicFileWriter::commit() {
  out_.flush();
  if (!out_) throw Error(fmt::format("{}: write failed (disk full?)", tmp_));
  out_.close();
  if (!out_) throw Error(fmt::format("{}: write failed (disk full?)", tmp_));
  std::error_code ec;
  std::filesystem::rename(tmp_, path_, ec);
  if (ec) throw Error(fmt::format("{}: cannot rename temporary file: {}", path_, ec.message()));
  committed_ = true;
}

}  // namespace helica
