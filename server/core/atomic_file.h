// Writing files so that a crash never leaves half of one (docs/architecture.md §11): the
// bytes go to "<file>.partial", which is renamed over `file` only once it is complete.
#pragma once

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

}  // namespace semap
