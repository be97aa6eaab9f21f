// The 3-D dense CRF's mean-field iterations on the GPU (shaders/crf_iterate.comp): the two
// kernels' neighbour graphs stay in device memory, and every iteration is one gather-only
// dispatch reading Q and writing the next Q (ping-pong buffers, no atomics). The graphs come
// from CrfGraphBuilderGpu (crf_graph_gpu.h) or buildNeighbourGraph (crf_reference.h).
#pragma once

#include <map>
#include <memory>
#include <utility>
#include <vector>

#include "gpu/buffer.h"
#include "gpu/crf/crf_options.h"
#include "gpu/crf/crf_reference.h"
#include "gpu/crf/device_cloud.h"
#include "gpu/crf/device_graph.h"
#include "gpu/pipeline.h"

namespace semap::gpu {
class Context;
}

namespace semap::gpu::crf {

struct CrfTimings {
  double upload_ms = 0;      // host to device (wall)
  double iterations_ms = 0;  // device time of all iterations (timestamps)
};

class CrfGpu {
 public:
  // `edge_array_bytes` lowers the per-slice edge array limit below the device's (0 = none).
  CrfGpu(Context& context, int classes, const CrfOptions& options, uint64_t edge_array_bytes = 0);
  // Q after options.iterations updates; N x classes. Graphs as from buildNeighbourGraph.
  std::vector<float> run(const CrfInput& input, const NeighbourGraph& smoothness,
                         const NeighbourGraph& semantic, CrfTimings* timings = nullptr);
  // Graphs sliced alike (as CrfGraphBuilderGpu makes them for the same options and limit).
  std::vector<float> run(const CrfInput& input, const DeviceGraph& smoothness,
                         const DeviceGraph& semantic, CrfTimings* timings = nullptr);
  // The same on a cloud in device memory; Q stays there (rows as the cloud's `probability`).
  Buffer run(const DeviceCloud& cloud, const DeviceGraph& smoothness, const DeviceGraph& semantic,
             CrfTimings* timings = nullptr);
  // Q from run(), N x classes on the host.
  static std::vector<float> download(const Buffer& q, uint32_t points, uint32_t classes);

 private:
  // Throws when `points` rows of Q exceed one binding.
  void checkSize(size_t points) const;
  // The update for the graphs' row layouts (GraphSlice::stride), built on first use.
  const Pipeline& pipeline(uint32_t stride1, uint32_t stride2);

  Context& context_;
  int classes_;
  CrfOptions options_;
  uint64_t edge_array_bytes_;
  uint32_t workgroup_size_;
  std::map<std::pair<uint32_t, uint32_t>, std::unique_ptr<Pipeline>> pipelines_;
};

}  // namespace semap::gpu::crf
