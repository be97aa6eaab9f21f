// The CRF's input in device memory, as its kernels read it: what `semap crf` uploads once
// and what the semantic map gathers from its own buffers without a trip through the host
// (map/gpu_semantic_map.h). Rows of classes are vec4 groups, padded with Q = 0 and
// log P = -1e30, which stay 0 and never win (shaders/crf_iterate.comp).
#pragma once

#include <cstdint>

#include "gpu/buffer.h"
#include "gpu/crf/crf_reference.h"

namespace semap::gpu {
class Context;
}

namespace semap::gpu::crf {

struct DeviceCloud {
  uint32_t points = 0;
  uint32_t classes = 0;
  Buffer position;     // vec4 per point (w unused)
  Buffer normal;       // vec4 per point, w = 0: kernel 1's features
  Buffer probability;  // classes in vec4 groups: kernel 2's features and the first Q
  Buffer log_p;        // log of `probability` (floored at 1e-30), same layout

  // Floats per point of `probability` and `log_p`.
  static uint32_t stride(uint32_t classes) { return (classes + 3) / 4 * 4; }
  uint32_t stride() const { return stride(classes); }

  static DeviceCloud upload(Context& context, const CrfInput& input);
};

}  // namespace semap::gpu::crf
