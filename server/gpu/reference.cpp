#include "gpu/reference.h"

#include <algorithm>
#include <limits>

namespace semap::gpu::reference {

uint32_t exclusiveScan(std::span<uint32_t> values) {
  uint32_t running = 0;
  for (uint32_t& v : values) {
    const uint32_t x = v;
    v = running;
    running += x;  // unsigned: wraps modulo 2^32, as on the GPU
  }
  return running;
}

double exclusiveScan(std::span<float> values) {
  double running = 0;
  for (float& v : values) {
    const double x = v;
    v = static_cast<float>(running);
    running += x;
  }
  return running;
}

uint32_t reduce(std::span<const uint32_t> values, ReduceOp::Kind kind) {
  switch (kind) {
    case ReduceOp::Kind::Sum: {
      uint32_t sum = 0;
      for (uint32_t v : values) sum += v;
      return sum;
    }
    case ReduceOp::Kind::Min:
      return values.empty() ? std::numeric_limits<uint32_t>::max()
                            : *std::min_element(values.begin(), values.end());
    case ReduceOp::Kind::Max:
      return values.empty() ? 0 : *std::max_element(values.begin(), values.end());
  }
  return 0;
}

double reduce(std::span<const float> values, ReduceOp::Kind kind) {
  switch (kind) {
    case ReduceOp::Kind::Sum: {
      double sum = 0;
      for (float v : values) sum += v;
      return sum;
    }
    case ReduceOp::Kind::Min:
      return values.empty() ? std::numeric_limits<float>::infinity()
                            : *std::min_element(values.begin(), values.end());
    case ReduceOp::Kind::Max:
      return values.empty() ? -std::numeric_limits<float>::infinity()
                            : *std::max_element(values.begin(), values.end());
  }
  return 0;
}

}  // namespace semap::gpu::reference
