// Label fusion on the CPU's cores, in place in the map's buffers: the same runs and the
// same per-point arithmetic as the shader (fusion_point.h), so the results are the GPU op's
// bit for bit. It reads and writes the buffers' memory directly, so it needs buffers the
// host can map (a CPU implementation of Vulkan or an integrated GPU: Buffer::hostVisible),
// and the caller must not have GPU work on them in flight.
#pragma once

#include <cstdint>
#include <span>

#include "gpu/ops/fusion.h"

namespace semap::gpu {

// Whether every buffer fuseLabelsCpu would touch can be mapped.
bool fusableOnCpu(const FusionPoints& points, const FusionObservation& view);

// Fuses `view` into the points of `runs` (as FuseLabelsOp::record); returns how many it
// observed. Throws std::invalid_argument for a buffer the host cannot map or a run beyond
// the points.
uint64_t fuseLabelsCpu(const FusionPoints& points, const FusionObservation& view,
                       std::span<const FusionRun> runs);

}  // namespace semap::gpu
