// The CRF's neighbour graphs in device memory, in slices of consecutive points so that no
// edge array exceeds one storage binding (128 MiB on lavapipe: 32 M edges, a 1 M-point map
// at K = 32). Kernels run once per slice; a slice's row offsets count from its own first
// edge. Neighbour indices and the row scales are global.
#pragma once

#include <cstdint>
#include <vector>

#include "gpu/buffer.h"
#include "gpu/crf/crf_reference.h"
#include "gpu/split_array.h"

namespace semap::gpu {
class Context;
struct DeviceInfo;
}  // namespace semap::gpu

namespace semap::gpu::crf {

// A slice's rows are either compact (stride 0: row r is [offset[r], offset[r + 1]) of
// index and weight) or slotted (stride K: row r is the first offset[r] of the K slots at
// r * K), as the GPU builds them with a cap of K neighbours: no pass to compact them.
struct GraphSlice {
  uint32_t begin = 0, count = 0;  // points [begin, begin + count)
  SplitArray offset;              // count + 1 (one chunk): offsets, or lengths when slotted
  Buffer index, weight;
  uint32_t edges = 0;  // neighbours kept in all
  uint32_t stride = 0;
};

struct DeviceGraph {
  std::vector<GraphSlice> slices;  // consecutive, covering every point
  Buffer row_scale;                // per point
  uint64_t edges = 0;

  size_t points() const { return slices.empty() ? 0 : slices.back().begin + slices.back().count; }
  static DeviceGraph upload(Context& context, const NeighbourGraph& graph, uint32_t slice_points);
  NeighbourGraph download() const;
};

// The largest byte size of one edge array: the device's binding and allocation limits, or
// `override_bytes` when that is lower (tests use it to exercise many slices); 0 = none.
uint64_t edgeArrayLimit(const DeviceInfo& device, uint64_t override_bytes);

// Points per slice when a point keeps at most `max_neighbours` neighbours (0: no cap, so one
// slice, checked against the limit once the edges are counted).
uint32_t slicePoints(size_t points, int max_neighbours, uint64_t edge_array_limit);

}  // namespace semap::gpu::crf
