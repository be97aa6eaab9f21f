// Four floats side by side, one per lane, through GCC's and Clang's vector extensions (SSE2
// on x86-64, NEON on ARM): arithmetic, comparisons (a LaneMask of -1 or 0 per lane) and
// `mask ? a : b` work lane by lane with each lane rounded as the scalar operation would be,
// so a loop over four items at once gives each the bits the one-item loop gives it.
#pragma once

#include <cstdint>
#include <cstring>

namespace semap {

using Lanes = float __attribute__((vector_size(16)));
using LaneMask = int32_t __attribute__((vector_size(16)));
inline constexpr int kLanes = 4;

inline Lanes loadLanes(const float* p) {
  Lanes v;
  std::memcpy(&v, p, sizeof v);
  return v;
}

}  // namespace semap
