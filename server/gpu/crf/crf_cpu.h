// The 3-D dense CRF on the CPU's cores, written for speed: the path a machine without a
// faster Vulkan device takes (on lavapipe, which runs its shaders on the same cores, this is
// faster: docs/benchmarks.md). It computes what crf_reference.h specifies, in float instead
// of double, and is tested against it:
// - the graphs have the reference's rows (the same candidates, in the same order) and its
//   weights within float rounding;
// - the iterations keep Q padded to a multiple of 8 classes, so that the inner loop over a
//   neighbour's row is a fixed number of vector operations, and drop the terms that are the
//   same for every class (softmax does not see them).
// Inputs in spatial order (dense_crf.h's mortonOrder) run several times faster: a point's
// neighbours then lie near it in memory.
#pragma once

#include <vector>

#include "gpu/crf/crf_options.h"
#include "gpu/crf/crf_reference.h"

namespace semap::gpu::crf {

// Kernel `kernel` (1 or 2) as buildNeighbourGraph builds it. Within a radius with stratified
// or no capping it runs here; "strongest" and the untruncated kernel (radius_sigmas 0, an
// O(N^2) test case) take the reference's builder.
NeighbourGraph buildGraphCpu(const CrfInput& input, const CrfOptions& options, int kernel);

// Q after options.iterations updates over the two graphs, as meanField computes it.
std::vector<float> meanFieldCpu(const CrfInput& input, const CrfOptions& options,
                                const NeighbourGraph& smoothness, const NeighbourGraph& semantic);

}  // namespace semap::gpu::crf
