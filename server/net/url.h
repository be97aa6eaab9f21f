// Decoding request targets safely: the only way a request path may reach the filesystem.
#pragma once

#include <optional>
#include <string>
#include <string_view>

namespace semap::net {

struct SplitTarget {
  std::string_view path;   // still encoded
  std::string_view query;  // after '?', still encoded; empty if none
};
SplitTarget splitTarget(std::string_view target);

// Whether `text` is well-formed UTF-8 (shortest forms, no surrogates).
bool isUtf8(std::string_view text);

// Percent-decodes `text`; '+' stays '+'. nullopt for a malformed escape ("%G1", "%2"), a
// decoded NUL byte, or a result that is not UTF-8 (names and paths go into JSON and SQLite).
std::optional<std::string> percentDecode(std::string_view text);

// A request path turned into a relative file path under a document root, or nullopt when it
// must be refused: not starting with '/', an encoded '/' or '\' (%2F, %5C), a backslash, a
// NUL, an empty, "." or ".." segment. "/" and paths ending in '/' map to ".../index.html".
std::optional<std::string> safeRelativePath(std::string_view encoded_path);

}  // namespace semap::net
