// The CRF's neighbour graphs built on the GPU (shaders/crf_graph.comp): a count pass over
// every point's candidates, ScanOp for the row offsets, a fill pass that writes the kept
// neighbours. The cell grid is binned on the host (one sort), rows are put in index order
// and normalised on the host, so the graph equals buildNeighborGraph's (same neighbours,
// weights to float rounding of exp). Stratified sampling or all neighbours; "strongest"
// stays on the CPU.
#pragma once

#include <memory>

#include "gpu/crf/crf_options.h"
#include "gpu/crf/crf_reference.h"
#include "gpu/ops/scan.h"
#include "gpu/pipeline.h"

namespace semap::gpu {
class Context;
}

namespace semap::gpu::crf {

class CrfGraphBuilderGpu {
 public:
  explicit CrfGraphBuilderGpu(Context& context);
  // Throws std::invalid_argument for Strongest sampling, radius_sigmas 0 or arrays beyond
  // one storage binding. `gpu_ms`, when given, receives the device time of both passes.
  NeighborGraph build(const CrfInput& input, const CrfOptions& options, int kernel,
                      double* gpu_ms = nullptr);

 private:
  Context& context_;
  ScanOp scan_;
};

}  // namespace semap::gpu::crf
