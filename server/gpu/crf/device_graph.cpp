#include "gpu/crf/device_graph.h"

#include <algorithm>
#include <stdexcept>
#include <string>

#include "gpu/context.h"

namespace semap::gpu::crf {

uint64_t edgeArrayLimit(const DeviceInfo& device, uint64_t override_bytes) {
  uint64_t limit = device.max_storage_buffer_range;
  if (device.max_memory_allocation_size != 0)
    limit = std::min(limit, device.max_memory_allocation_size);
  if (override_bytes != 0) limit = std::min(limit, override_bytes);
  return limit;
}

uint32_t slicePoints(size_t points, int max_neighbours, uint64_t limit) {
  const uint64_t all = std::max<uint64_t>(points, 1);
  if (max_neighbours <= 0) return static_cast<uint32_t>(all);
  const uint64_t fit = limit / (4ull * static_cast<uint64_t>(max_neighbours));
  if (fit == 0) throw std::invalid_argument("crf: an edge array cannot hold one point's row");
  return static_cast<uint32_t>(std::min(all, fit));
}

DeviceGraph DeviceGraph::upload(Context& context, const NeighbourGraph& g, uint32_t slice_points) {
  const size_t n = g.offset.empty() ? 0 : g.offset.size() - 1;
  DeviceGraph d;
  d.row_scale = uploadBuffer(context, g.row_scale, "crf.row_scale");
  d.edges = g.index.size();
  for (size_t begin = 0; begin < n; begin += slice_points) {
    const auto count = static_cast<uint32_t>(std::min<size_t>(slice_points, n - begin));
    const uint32_t first = g.offset[begin], last = g.offset[begin + count];
    std::vector<uint32_t> offset(count + 1);
    for (uint32_t k = 0; k <= count; ++k) offset[k] = g.offset[begin + k] - first;
    SplitArray offset_buffer(context, count + 1, 4, "crf.offset");
    if (offset_buffer.chunks() != 1)
      throw std::invalid_argument("crf: too many points in one graph slice");
    offset_buffer.uploadSpan(std::span<const uint32_t>(offset));
    const auto index = std::span<const uint32_t>(g.index).subspan(first, last - first);
    const auto weight = std::span<const float>(g.weight).subspan(first, last - first);
    d.slices.push_back(GraphSlice{static_cast<uint32_t>(begin), count, std::move(offset_buffer),
                                  uploadBuffer(context, index, "crf.index"),
                                  uploadBuffer(context, weight, "crf.weight"), last - first});
  }
  return d;
}

NeighbourGraph DeviceGraph::download() const {
  NeighbourGraph g;
  const size_t n = points();
  g.offset.assign(n + 1, 0);
  g.index.resize(edges);
  g.weight.resize(edges);
  g.row_scale.resize(n);
  uint32_t at = 0;
  for (const GraphSlice& s : slices) {
    std::vector<uint32_t> offset(s.count + 1);
    s.offset.downloadSpan(std::span<uint32_t>(offset));
    if (s.stride == 0) {
      for (uint32_t k = 0; k <= s.count; ++k) g.offset[s.begin + k] = at + offset[k];
      if (s.edges > 0) {
        s.index.downloadSpan(std::span<uint32_t>(g.index).subspan(at, s.edges));
        s.weight.downloadSpan(std::span<float>(g.weight).subspan(at, s.edges));
      }
      at += s.edges;
      continue;
    }
    std::vector<uint32_t> index(size_t{s.count} * s.stride);
    std::vector<float> weight(index.size());
    s.index.downloadSpan(std::span<uint32_t>(index));
    s.weight.downloadSpan(std::span<float>(weight));
    for (uint32_t k = 0; k < s.count; ++k) {
      if (offset[k] > s.stride || at + offset[k] > edges)
        throw std::runtime_error("crf: a slotted graph row is longer than its slots");
      g.offset[s.begin + k] = at;
      std::copy_n(&index[size_t{k} * s.stride], offset[k], &g.index[at]);
      std::copy_n(&weight[size_t{k} * s.stride], offset[k], &g.weight[at]);
      at += offset[k];
    }
    g.offset[s.begin + s.count] = at;
  }
  if (n > 0) row_scale.downloadSpan(std::span<float>(g.row_scale));
  return g;
}

}  // namespace semap::gpu::crf
