// Whether this test binary is built with AddressSanitizer or ThreadSanitizer, which run the
// code (the ray caster and SLAM most) 10-30 times slower: long tests shorten their inputs
// there and leave accuracy bounds to the release build.
#pragma once

namespace semap::test {

#ifdef SEMAP_SANITIZED  // set by cmake/warnings.cmake
inline constexpr bool kSanitized = true;
#else
inline constexpr bool kSanitized = false;
#endif

}  // namespace semap::test
