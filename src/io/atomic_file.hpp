// Atomic file output: write to a temporary next to the target, then rename over it,
// so readers never see a half-written file and a crash leaves the previous version.
#pragma once

#include <cstddef>
#include <fstream>
#include <string>
#include <string_view>

namespace helica {

void write_file_atomic(const std::string& path, std::string_view contents);

// The same, streamed: bytes go to the temporary as they are written (no copy of the whole file
// in memory); commit() renames it over the target. Destroyed without commit() (an error on the
// way), it removes the temporary and leaves the target as it was.
class AtomicFileWriter {
 public:
  explicit AtomicFileWriter(std::string path);
  ~AtomicFileWriter();
  AtomicFileWriter(const AtomicFileWriter&) = delete;
  AtomicFileWriter& operator=(const AtomicFileWriter&) = delete;
  void write(const void* data, std::size_t size);
  void commit();

 private:
  std::string path_, tmp_;
  std::ofstream out_;
  bool committed_ = false;
};

}  // namespace helica
