// What every harness shares: the input as text, and a check that aborts (which libFuzzer
// reports as a crash and saves the input) when a parser breaks its own promise. Exceptions
// a parser documents are caught by each harness; any other escapes and is a finding too.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string_view>

namespace semap::fuzz {

inline std::string_view text(const uint8_t* data, size_t size) {
  return {reinterpret_cast<const char*>(data), size};
}

inline void check(bool ok, std::string_view what) {
  if (ok) return;
  std::fprintf(stderr, "fuzz check failed: %.*s\n", static_cast<int>(what.size()), what.data());
  std::abort();
}

}  // namespace semap::fuzz
