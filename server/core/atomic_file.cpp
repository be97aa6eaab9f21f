#include "core/atomic_file.h"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <fstream>
#include <stdexcept>
#include <string>
#include <system_error>

namespace semap {
namespace {

std::runtime_error cannotWrite(const std::filesystem::path& file, int error) {
  return std::runtime_error("cannot write " + file.string() + ": " +
                            std::generic_category().message(error));
}

void removeQuietly(const std::filesystem::path& partial) {
  std::error_code ignored;
  std::filesystem::remove(partial, ignored);
}

// `partial`, complete, under its final name.
void renameComplete(const std::filesystem::path& partial, const std::filesystem::path& file) {
  std::error_code ec;
  std::filesystem::rename(partial, file, ec);
  if (ec) {
    removeQuietly(partial);
    throw std::runtime_error("cannot write " + file.string() + ": " + ec.message());
  }
}

}  // namespace

void writeFileAtomically(const std::filesystem::path& file, std::string_view bytes) {
  writeFileAtomically(file, [&](std::ostream& out) {
    out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  });
}

void writeFileAtomically(const std::filesystem::path& file,
                         const std::function<void(std::ostream&)>& write) {
  const std::filesystem::path partial = file.string() + ".partial";
  {
    std::ofstream out(partial, std::ios::binary);
    try {
      if (out) write(out);
    } catch (...) {
      out.close();
      removeQuietly(partial);
      throw;
    }
    if (out) out.close();  // the last bytes are written here: a full disk may show only now
    if (!out) {
      const int error = errno;  // the failed write(2) or open(2): "No space left on device"
      removeQuietly(partial);
      throw cannotWrite(file, error);
    }
  }
  renameComplete(partial, file);
}

void OffsetWriter::write(uint64_t offset, std::string_view bytes) const {
  while (!bytes.empty()) {
    const ssize_t written = ::pwrite(fd_, bytes.data(), bytes.size(), static_cast<off_t>(offset));
    if (written < 0 && errno == EINTR) continue;
    if (written <= 0) throw cannotWrite(file_, written < 0 ? errno : ENOSPC);
    bytes.remove_prefix(static_cast<size_t>(written));
    offset += static_cast<uint64_t>(written);
  }
}

void writeFileAtomicallyAtOffsets(const std::filesystem::path& file,
                                  const std::function<void(const OffsetWriter&)>& write) {
  const std::filesystem::path partial = file.string() + ".partial";
  const int fd = ::open(partial.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0666);
  if (fd < 0) throw cannotWrite(file, errno);
  try {
    write(OffsetWriter(fd, file));
  } catch (...) {
    ::close(fd);
    removeQuietly(partial);
    throw;
  }
  if (::close(fd) != 0) {  // where the file system reports a full disk only now
    const int error = errno;
    removeQuietly(partial);
    throw cannotWrite(file, error);
  }
  renameComplete(partial, file);
}

}  // namespace semap
