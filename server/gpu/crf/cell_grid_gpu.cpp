#include "gpu/crf/cell_grid_gpu.h"

#include <algorithm>
#include <stdexcept>

#include "gpu/context.h"
#include "gpu/crf/cell_grid.h"
#include "gpu/recorder.h"
#include "gpu/split_array.h"
#include "shaders/crf_cell_grid.h"

namespace semap::gpu::crf {
namespace {

// Must match `Push` in shaders/crf_cell_grid.comp.
struct CellGridPush {
  uint32_t points, records;
  float cell;
};

constexpr uint32_t kWorkgroupSize = 256;

}  // namespace

CellGridBuilderGpu::CellGridBuilderGpu(Context& context, GridBuild where)
    : context_(context),
      on_host_(where == GridBuild::Host ||
               (where == GridBuild::Auto && context.info().type == "cpu")),
      sort_(context),
      scan_(context, ElementType::U32) {
  const uint32_t wg = std::min(kWorkgroupSize, context.info().max_workgroup_invocations);
  for (uint32_t mode = 0; mode < 5; ++mode)
    passes_[mode] = std::make_unique<Pipeline>(
        context, PipelineDesc{"crf_cell_grid",
                              crf_cell_grid,
                              12,
                              sizeof(CellGridPush),
                              {wg, mode, static_cast<uint32_t>(kCellReach)}});
}

CellGridBuilderGpu::~CellGridBuilderGpu() = default;

DeviceCellGrid DeviceCellGrid::upload(Context& context, const CellGrid& grid) {
  DeviceCellGrid g;
  g.radius = grid.radius;
  g.cell = grid.cell;
  g.points = static_cast<uint32_t>(grid.order.size());
  g.cells = static_cast<uint32_t>(grid.cells());
  std::vector<int32_t> cell_of(4 * std::max<size_t>(g.points, 1), 0);
  for (size_t i = 0; i < g.points; ++i) {
    for (int a = 0; a < 3; ++a) cell_of[4 * i + a] = grid.cell_of[i][a];
    cell_of[4 * i + 3] = static_cast<int32_t>(grid.cell_index[i]);
  }
  g.cell_of = uploadBuffer(context, cell_of, "crf_grid.cell_of");
  g.order = uploadBuffer(context, grid.order, "crf_grid.order");
  g.occupied = uploadBuffer(context, grid.occupied, "crf_grid.occupied");
  g.first_cell = uploadBuffer(context, grid.first_cell, "crf_grid.first_cell");
  return g;
}

DeviceCellGrid CellGridBuilderGpu::buildOnHost(const Buffer& positions, uint32_t points,
                                               double radius) const {
  std::vector<Eigen::Vector4f> padded(points);
  positions.downloadSpan(std::span<Eigen::Vector4f>(padded));
  std::vector<Eigen::Vector3f> cloud(points);
  for (size_t i = 0; i < points; ++i) cloud[i] = padded[i].head<3>();
  return DeviceCellGrid::upload(context_, buildCellGrid(cloud, radius));
}

// Long because the two submissions share their buffers and bindings: the first sorts and
// counts, the host then sizes the cell tables from the counts, the second fills them.
DeviceCellGrid CellGridBuilderGpu::build(const Buffer& positions, uint32_t points, double radius,
                                         double* gpu_ms) {
  if (!(radius > 0)) throw std::invalid_argument("crf cell grid: radius must be positive");
  if (positions.size() < uint64_t{points} * 16)
    throw std::invalid_argument("crf cell grid: the position buffer holds fewer points");
  if (on_host_) {
    if (gpu_ms != nullptr) *gpu_ms = 0;  // host work only
    return buildOnHost(positions, points, radius);
  }
  DeviceCellGrid g;
  g.radius = static_cast<float>(radius);
  g.cell = static_cast<float>(radius / kCellsPerRadius);
  g.points = points;
  const uint64_t records = sort_.sortedLength(points);
  const uint64_t per_point = std::max<uint64_t>(points, 1);
  g.cell_of = Buffer(context_, 16 * per_point, MemoryUsage::Device, "crf_grid.cell_of");
  g.order = Buffer(context_, 4 * per_point, MemoryUsage::Device, "crf_grid.order");
  const Buffer sorted(context_, 16 * records, MemoryUsage::Device, "crf_grid.records");
  const SplitArray cell_starts(context_, per_point, 4, "crf_grid.cell_starts");
  const SplitArray column_starts(context_, per_point, 4, "crf_grid.column_starts");
  if (cell_starts.chunks() != 1)
    throw std::invalid_argument("crf cell grid: " + std::to_string(points) +
                                " points exceed one storage binding");
  const Buffer counts(context_, 16, MemoryUsage::Device, "crf_grid.counts");
  const Buffer status(context_, 16, MemoryUsage::Device, "crf_grid.status");
  // The second submission's tables; placeholders until the counts are known.
  g.occupied = Buffer(context_, 16, MemoryUsage::Device, "crf_grid.occupied");
  Buffer columns(context_, 16, MemoryUsage::Device, "crf_grid.columns");
  Buffer neighbours(context_, 16, MemoryUsage::Device, "crf_grid.neighbour_columns");
  g.first_cell = Buffer(context_, 16, MemoryUsage::Device, "crf_grid.first_cell");
  const CellGridPush push{points, static_cast<uint32_t>(records), g.cell};
  auto dispatch = [&](Recorder& recorder, int mode, uint64_t threads) {
    recorder.dispatch(
        *passes_[mode],
        {read(positions), readWrite(g.cell_of), readWrite(sorted), readWrite(cell_starts.chunk(0)),
         readWrite(column_starts.chunk(0)), read(counts), write(g.order), readWrite(g.occupied),
         readWrite(columns), write(g.first_cell), readWrite(status), readWrite(neighbours)},
        push, Grid::linear((threads + kWorkgroupSize - 1) / kWorkgroupSize, context_.info()));
  };

  Recorder counting(context_);
  counting.timestamp("start");
  counting.fill(status, 0);
  counting.fill(counts, 0);
  dispatch(counting, 0, records);
  sort_.record(counting, sorted, records);
  if (points > 0) {
    dispatch(counting, 1, points);
    scan_.record(counting, cell_starts, &counts, 0);
    scan_.record(counting, column_starts, &counts, 4);
  }
  counting.timestamp("count");
  counting.submitAndWait();
  uint32_t result[4] = {0, 0, 0, 0};
  counts.downloadSpan(std::span<uint32_t>(result, 2));
  status.downloadSpan(std::span<uint32_t>(result + 2, 1));
  if (result[2] & 1u) throw std::invalid_argument("crf cell grid: a position is not finite");
  if (result[2] & 2u)
    throw std::invalid_argument(
        "crf cell grid: the map spans more than 2^20 cells; the CRF radius is too small for its "
        "extent");
  g.cells = result[0];
  g.occupied =
      Buffer(context_, 16 * (uint64_t{g.cells} + 1), MemoryUsage::Device, "crf_grid.occupied");
  columns =
      Buffer(context_, 16 * (uint64_t{result[1]} + 1), MemoryUsage::Device, "crf_grid.columns");
  neighbours = Buffer(context_, std::max<uint64_t>(16, 4ull * result[1] * kMaxCandidateRanges),
                      MemoryUsage::Device, "crf_grid.neighbour_columns");
  g.first_cell = Buffer(context_, std::max<uint64_t>(16, 4ull * g.cells * kMaxCandidateRanges),
                        MemoryUsage::Device, "crf_grid.first_cell");
  Recorder filling(context_);
  filling.timestamp("start");
  if (points > 0) {
    dispatch(filling, 2, points);
    dispatch(filling, 3, points);  // one thread a column or a cell: never more than points
    dispatch(filling, 4, points);
  } else {
    const uint32_t end[4] = {0x7fffffffu, 0, kNoCell, 0};  // the end marker alone
    g.occupied.uploadSpan(std::span<const uint32_t>(end));
  }
  filling.timestamp("fill");
  filling.submitAndWait();
  if (gpu_ms != nullptr) *gpu_ms = counting.totalMs() + filling.totalMs();

  return g;
}

}  // namespace semap::gpu::crf
