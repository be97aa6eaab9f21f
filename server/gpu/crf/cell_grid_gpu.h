// The CRF's cell grid (cell_grid.h) built on the device from positions already there: the
// points' cell keys sorted (gpu/ops/sort.h), cell and column starts scanned, then the
// occupied cells and their neighbour table written (shaders/crf_cell_grid.comp). The buffers
// hold exactly what buildCellGrid computes, in the layout shaders/crf_graph.comp reads, so a
// graph built on them is the reference's; nothing but two counts comes back to the host.
// On a CPU implementation of Vulkan the host builds it instead (GridBuild).
#pragma once

#include <cstdint>
#include <memory>

#include "gpu/buffer.h"
#include "gpu/ops/scan.h"
#include "gpu/ops/sort.h"
#include "gpu/pipeline.h"

namespace semap::gpu {
class Context;
}

namespace semap::gpu::crf {

struct CellGrid;

// Where the grid is built. Auto: on the device, unless it is a CPU implementation of Vulkan
// (lavapipe): its memory is the host's, and the host's sort and walk (cell_grid.cpp) are
// 10x faster than the same work emulated there (45 ms against 550 ms at 400 k points).
enum class GridBuild { Auto, Host, Device };

struct DeviceCellGrid {
  float radius = 0, cell = 0;  // as CellGrid's
  uint32_t points = 0, cells = 0;
  Buffer cell_of;     // per point, ivec4: its cell (x, y, z), in w its cell index
  Buffer order;       // CellGrid::order
  Buffer occupied;    // CellGrid::occupied (GridCell)
  Buffer first_cell;  // CellGrid::first_cell

  static DeviceCellGrid upload(Context& context, const CellGrid& grid);
};

class CellGridBuilderGpu {
 public:
  explicit CellGridBuilderGpu(Context& context, GridBuild where = GridBuild::Auto);
  ~CellGridBuilderGpu();

  // The grid of `points` positions (vec4, w ignored) for a truncation radius. Throws
  // std::invalid_argument as buildCellGrid does: radius not positive, a position not finite,
  // a map wider than the keys' 2^20 cells. `gpu_ms`, when given, receives the device time (0
  // when built on the host).
  DeviceCellGrid build(const Buffer& positions, uint32_t points, double radius,
                       double* gpu_ms = nullptr);

 private:
  DeviceCellGrid buildOnHost(const Buffer& positions, uint32_t points, double radius) const;

  Context& context_;
  bool on_host_;
  SortOp sort_;
  ScanOp scan_;
  std::unique_ptr<Pipeline> passes_[5];  // shaders/crf_cell_grid.comp's MODE 0-4
};

}  // namespace semap::gpu::crf
