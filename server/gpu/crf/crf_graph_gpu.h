// The CRF's neighbour graphs built on the GPU (shaders/crf_graph.comp), left in device memory
// for the iterations, in slices (device_graph.h). With a cap of K neighbours, one pass writes
// every row into its K slots (ReduceOp counts the edges); without, a count pass over every
// point's candidates, ScanOp for the row offsets, and a fill pass. Then a pass that
// normalises. The cell grid is built on the device too (cell_grid_gpu.h). The graph equals
// buildNeighbourGraph's: the same neighbours in the same order, weights to float rounding of exp
// (so with "strongest" a near-tie at the K-th place may fall the other way).
#pragma once

#include <map>
#include <memory>
#include <tuple>

#include "gpu/crf/cell_grid_gpu.h"
#include "gpu/crf/crf_gpu.h"
#include "gpu/crf/crf_options.h"
#include "gpu/crf/crf_reference.h"
#include "gpu/crf/device_cloud.h"
#include "gpu/ops/reduce.h"
#include "gpu/ops/scan.h"
#include "gpu/pipeline.h"

namespace semap::gpu {
class Context;
}

namespace semap::gpu::crf {

class CrfGraphBuilderGpu {
 public:
  // `edge_array_bytes` lowers the per-slice edge array limit below the device's (0 = none).
  explicit CrfGraphBuilderGpu(Context& context, uint64_t edge_array_bytes = 0,
                              GridBuild grid = GridBuild::Auto);
  // Throws std::invalid_argument for radius_sigmas 0 or per-point arrays beyond one storage
  // binding. `gpu_ms`, when given, receives the device time of all passes.
  DeviceGraph build(const DeviceCloud& cloud, const CrfOptions& options, int kernel,
                    double* gpu_ms = nullptr);
  // The same for a cloud on the host (uploaded first).
  DeviceGraph build(const CrfInput& input, const CrfOptions& options, int kernel,
                    double* gpu_ms = nullptr);

 private:
  // A pass's pipeline for a feature length and a sampling, built on first use: pipeline
  // creation is a
  // shader compile (tenths of a second on lavapipe).
  const Pipeline& pipeline(uint32_t mode, uint32_t features, bool strongest);

  Context& context_;
  uint64_t edge_array_bytes_;
  CellGridBuilderGpu grids_;
  ScanOp scan_;
  ReduceOp sum_;
  std::map<std::tuple<uint32_t, uint32_t, bool>, std::unique_ptr<Pipeline>> pipelines_;
};

}  // namespace semap::gpu::crf
