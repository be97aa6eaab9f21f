// Writing files so that a crash never leaves half of one (docs/architecture.md §11): the bytes go
// to
// "<file>.partial", which is renamed over `file` only once it is complete.
#pragma once

#include <filesystem>
#include <string_view>

namespace semap {

// Throws std::runtime_error naming the file when it cannot be written; the partial file is
// removed then.
void writeFileAtomically(const std::filesystem::path& file, std::string_view bytes);

}  // namespace semap
