// The 3-D dense CRF as one call: what `semap crf`, the benchmark and the mapping pipeline
// use. Points are first put in a spatial (Morton) order, so that a point's neighbours are
// near it in memory — on a map the input order follows keyframes and pixel rows, and
// gathering neighbours scattered over the whole array costs more than the arithmetic — then
// both kernels' graphs are built (on the GPU, or in C++ without truncation), the mean-field runs on
// the GPU, and Q comes back in the input's order.
#pragma once

#include <memory>
#include <vector>

#include "gpu/crf/crf_gpu.h"
#include "gpu/crf/crf_graph_gpu.h"
#include "gpu/crf/crf_options.h"
#include "gpu/crf/crf_reference.h"

namespace semap::gpu {
class Context;
}

namespace semap::gpu::crf {

struct DenseCrfReport {
  double order_ms = 0;         // spatial ordering (wall)
  double graph_ms = 0;         // both graphs (wall, including host work)
  double graph_device_ms = 0;  // their device time; 0 when built in C++
  bool graph_on_gpu = false;
  double iterations_ms = 0;  // device time of the iterations
  double total_ms = 0;       // wall, from input to output
  uint64_t edges[2] = {0, 0};
};

// `order` such that order[k] is the input index of the k-th point along a Morton curve over
// cells of edge `cell` (ties by index).
std::vector<uint32_t> mortonOrder(const std::vector<Eigen::Vector3f>& position, double cell);
CrfInput permuted(const CrfInput& input, const std::vector<uint32_t>& order);

class DenseCrf {
 public:
  // `options` with bandwidths resolved (CrfOptions::resolved). `edge_array_bytes` lowers the
  // graphs' per-slice limit below the device's (0 = none; tests use it).
  DenseCrf(Context& context, int classes, const CrfOptions& options, uint64_t edge_array_bytes = 0);
  // Q, N x classes in the input's order.
  std::vector<float> run(const CrfInput& input, DenseCrfReport* report = nullptr);

 private:
  CrfOptions options_;
  CrfGpu iterations_;
  CrfGraphBuilderGpu graphs_;
};

}  // namespace semap::gpu::crf
