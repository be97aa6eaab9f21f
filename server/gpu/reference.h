// C++ references for the GPU kernels in gpu/ops: the answers the tests compare against.
// Integer results must match the GPU exactly; float results within a stated tolerance,
// since the GPU adds in a different order.
#pragma once

#include <cstdint>
#include <span>

#include "gpu/ops/reduce.h"

namespace semap::gpu::reference {

// In-place exclusive prefix sum; returns the total. uint32 wraps modulo 2^32.
uint32_t exclusiveScan(std::span<uint32_t> values);
// Float version, accumulated in double (the accurate answer, not the GPU's rounding).
double exclusiveScan(std::span<float> values);

uint32_t reduce(std::span<const uint32_t> values, ReduceOp::Kind kind);
// Sums accumulate in double; min/max are exact.
double reduce(std::span<const float> values, ReduceOp::Kind kind);

}  // namespace semap::gpu::reference
