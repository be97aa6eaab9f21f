// Writing files so that a crash never leaves half of one (docs/architecture.md §11): the
// bytes go to "<file>.partial", which is renamed over `file` only once it is complete.
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <iosfwd>
#include <string_view>

namespace semap {

// Throws std::runtime_error naming the file when it cannot be written; the partial file is
// removed then.
void writeFileAtomically(const std::filesystem::path& file, std::string_view bytes);
// The same with the bytes written by `write` to the stream it is given, for files too big to
// build in memory first. An exception from `write` removes the partial file and propagates.
void writeFileAtomically(const std::filesystem::path& file,
                         const std::function<void(std::ostream&)>& write);

// A file being written at offsets of the writer's choosing, by any number of threads at once.
class OffsetWriter {
 public:
  // All of `bytes` at `offset`; throws std::runtime_error naming the file (a full disk).
  void write(uint64_t offset, std::string_view bytes) const;

 private:
  friend void writeFileAtomicallyAtOffsets(const std::filesystem::path&,
                                           const std::function<void(const OffsetWriter&)>&);
  OffsetWriter(int fd, const std::filesystem::path& file) : fd_(fd), file_(file) {}
  int fd_;
  const std::filesystem::path& file_;
};

// The same with the bytes written through `write`'s OffsetWriter, in any order and from as
// many threads as it likes, for big files encoded on all cores.
void writeFileAtomicallyAtOffsets(const std::filesystem::path& file,
                                  const std::function<void(const OffsetWriter&)>& write);

}  // namespace semap
