// Atomic file output: write to a temporary next to the target, then rename over it,
// so readers never see a half-written file and a crash leaves the previous version.
#pragma once

#include <cstddef>
#include <string>
#include <string_view>

namespace helica {

// synced: the file and its folder are flushed to disk (fsync) before and after the rename, so
// that a power cut leaves the old or the new file, never an empty one (checkpoints, beds).
enum class Durability { buffered, synced };

// A folder and its parents, made where missing; throws helica::IoError naming the folder when
// it cannot be made or a file is in its place.
void create_folder(const std::string& path);

// Throws helica::IoError naming the path and the operation that failed.
void write_file_atomic(const std::string& path, std::string_view contents,
                       Durability durability = Durability::buffered);

// The same, streamed: bytes go to the temporary as they are written (no copy of the whole file
// in memory); commit() renames it over the target. Destroyed without commit() (an error on the
// way), it removes the temporary and leaves the target as it was. The temporary's name is
// unique to the host and process, so that two processes writing one path do not mix bytes.
class AtomicFileWriter {
 public:
  explicit AtomicFileWriter(std::string path, Durability durability = Durability::buffered);
  ~AtomicFileWriter();
  AtomicFileWriter(const AtomicFileWriter&) = delete;
  AtomicFileWriter& operator=(const AtomicFileWriter&) = delete;
  void write(const void* data, std::size_t size);
  void commit();

 private:
  static constexpr std::size_t kBufferBytes = std::size_t{1} << 20;
  void flush_buffer();
  void write_through(const char* p, std::size_t size);

  std::string path_, tmp_;
  std::string buffer_;
  Durability durability_;
  int fd_ = -1;
  int failed_errno_ = 0;  // the first write's failure, reported by commit()
  bool committed_ = false;
};

}  // namespace helica
