#include "core/atomic_file.h"

#include <cerrno>
#include <fstream>
#include <stdexcept>
#include <string>
#include <system_error>

namespace semap {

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
      std::error_code ignored;
      std::filesystem::remove(partial, ignored);
      throw;
    }
    if (out) out.close();  // the last bytes are written here: a full disk may show only now
    if (!out) {
      const int error = errno;  // the failed write(2) or open(2): "No space left on device"
      std::error_code ignored;
      std::filesystem::remove(partial, ignored);
      throw std::runtime_error("cannot write " + file.string() + ": " +
                               std::generic_category().message(error));
    }
  }
  std::error_code ec;
  std::filesystem::rename(partial, file, ec);
  if (ec) {
    std::filesystem::remove(partial, ec);
    throw std::runtime_error("cannot write " + file.string() + ": " + ec.message());
  }
}

}  // namespace semap
