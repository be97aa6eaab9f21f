// The CRF's neighbour graphs built on the GPU (shaders/crf_graph.comp): a count pass over
// every point's candidates, ScanOp for the row offsets, a fill pass that writes the kept
// neighbours. The cell grid is binned on the host (one sort), rows are put in index order
// and normalised on the host, so the graph equals buildNeighborGraph's (same neighbours,
// weights to float rounding of exp). Stratified sampling or all neighbours; "strongest"
// stays on the CPU.
#pragma once

#include <map>
#include <memory>
#include <utility>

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
  // The count (mode 0) and fill (mode 1) pipelines for a feature length, built on first use:
  // pipeline creation is a shader compile (tenths of a second on lavapipe).
  const Pipeline& pipeline(uint32_t mode, uint32_t features);

  Context& context_;
  ScanOp scan_;
  std::map<std::pair<uint32_t, uint32_t>, std::unique_ptr<Pipeline>> pipelines_;
};

}  // namespace semap::gpu::crf
