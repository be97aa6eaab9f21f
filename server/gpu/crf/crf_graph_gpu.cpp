#include "gpu/crf/crf_graph_gpu.h"

#include <array>
#include <bit>
#include <stdexcept>

#include "gpu/buffer.h"
#include "gpu/context.h"
#include "gpu/crf/cell_grid.h"
#include "gpu/recorder.h"
#include "gpu/split_array.h"
#include "shaders/crf_graph.h"

namespace semap::gpu::crf {
namespace {

// Must match `Push` in shaders/crf_graph.comp.
struct GraphPush {
  uint32_t first, count;  // the slice's points (gpu/crf/device_graph.h)
  uint32_t table_mask, keep, normalization, strongest;
  float radius2, cell, inv_2_theta_p2, inv_2_theta_g2;
  float mean_scale;  // "mean": points / sum of all rows' kernel sums (set before MODE 2)
};

// One point per thread; threads loop over many candidates, so small workgroups balance.
constexpr uint32_t kWorkgroupSize = 64;
constexpr uint32_t kEmptySlot = 0xffffffffu;

// Must match tableSlot in shaders/crf_graph.comp.
uint32_t tableSlot(uint32_t x_word, uint32_t y_word, uint32_t mask) {
  return (y_word * 0x9E3779B1u ^ x_word * 0x85EBCA77u) & mask;
}

uint32_t normalizationCode(Normalization n) {
  switch (n) {
    case Normalization::None:
      return 0;
    case Normalization::Symmetric:
      return 1;
    case Normalization::After:
      return 2;
    case Normalization::Mean:
      return 3;
  }
  return 0;
}

// The grid's columns as a linear-probing hash table with twice as many slots as columns:
// (x word, y word, first cell, end cell) per slot.
std::vector<uint32_t> columnTable(const CellGrid& grid, uint32_t* mask) {
  const uint32_t slots = std::bit_ceil(static_cast<uint32_t>(2 * grid.columns.size() + 1));
  std::vector<uint32_t> table(4 * size_t{slots}, 0);
  for (uint32_t s = 0; s < slots; ++s) table[4 * s] = kEmptySlot;
  for (const auto& [key, cells] : grid.columns) {
    const auto x = static_cast<uint32_t>(key >> 32), y = static_cast<uint32_t>(key);
    uint32_t s = tableSlot(x, y, slots - 1);
    while (table[4 * s] != kEmptySlot) s = (s + 1) & (slots - 1);
    table[4 * s] = x, table[4 * s + 1] = y, table[4 * s + 2] = cells.first,
              table[4 * s + 3] = cells.second;
  }
  *mask = slots - 1;
  return table;
}

std::span<const std::byte> asBytes(const GraphPush& push) {
  return std::as_bytes(std::span<const GraphPush>(&push, 1));
}

}  // namespace

CrfGraphBuilderGpu::CrfGraphBuilderGpu(Context& context, uint64_t edge_array_bytes)
    : context_(context), edge_array_bytes_(edge_array_bytes), scan_(context, ElementType::U32) {}

const Pipeline& CrfGraphBuilderGpu::pipeline(uint32_t mode, uint32_t features) {
  std::unique_ptr<Pipeline>& slot = pipelines_[{mode, features}];
  if (!slot) {
    const uint32_t wg = std::min(kWorkgroupSize, context_.info().max_workgroup_invocations);
    slot = std::make_unique<Pipeline>(
        context_, PipelineDesc{"crf_graph",
                               crf_graph,
                               14,
                               sizeof(GraphPush),
                               {wg, mode, features, static_cast<uint32_t>(kCellReach)}});
  }
  return *slot;
}

DeviceGraph CrfGraphBuilderGpu::build(const CrfInput& in, const CrfOptions& o, int kernel,
                                      double* gpu_ms) {
  if (!(o.radius_sigmas > 0))
    throw std::invalid_argument("crf graph on the GPU: needs radius_sigmas > 0");
  const size_t n = in.size();
  const double theta_p = kernel == 1 ? o.theta_pn : o.theta_ps;
  const double theta_g = kernel == 1 ? o.theta_n : o.theta_s;
  const uint32_t features = kernel == 1 ? 3u : static_cast<uint32_t>(in.classes);
  const uint64_t binding = edgeArrayLimit(context_.info(), 0);
  if (n * ((features + 3) / 4) * 16 > binding || n * 16 > binding)
    throw std::invalid_argument("crf graph on the GPU: " + std::to_string(n) +
                                " points exceed one storage binding");

  const CellGrid grid = buildCellGrid(in.position, o.radius_sigmas * theta_p);
  uint32_t table_mask = 0;
  const std::vector<uint32_t> table = columnTable(grid, &table_mask);
  std::vector<float> position(4 * n);
  std::vector<int32_t> cells(4 * n, 0);
  const uint32_t stride = (features + 3) / 4 * 4;  // vec4 groups, zero-padded
  std::vector<float> feature(n * stride, 0.0f);
  for (size_t i = 0; i < n; ++i) {
    for (int a = 0; a < 3; ++a) {
      position[4 * i + a] = in.position[i][a];
      cells[4 * i + a] = grid.cell_of[i][a];
    }
    for (uint32_t f = 0; f < features; ++f)
      feature[i * stride + f] = kernel == 1 ? in.normal[i][f] : in.probability[i * features + f];
  }
  const Buffer position_buffer = uploadBuffer(context_, position, "crf_graph.position");
  const Buffer cell_buffer = uploadBuffer(context_, cells, "crf_graph.cells");
  const Buffer order_buffer = uploadBuffer(context_, grid.order, "crf_graph.order");
  const Buffer table_buffer = uploadBuffer(context_, table, "crf_graph.columns");
  const Buffer cell_z_buffer = uploadBuffer(context_, grid.cell_z, "crf_graph.cell_z");
  const Buffer cell_begin_buffer = uploadBuffer(context_, grid.cell_begin, "crf_graph.cell_begin");
  const Buffer feature_buffer = uploadBuffer(context_, feature, "crf_graph.features");
  const Buffer degree(context_, std::max<size_t>(16, 4 * n), MemoryUsage::Device,
                      "crf_graph.degree");
  DeviceGraph graph;
  graph.row_scale =
      Buffer(context_, std::max<size_t>(16, 4 * n), MemoryUsage::Device, "crf_graph.row_scale");
  const uint64_t limit = edgeArrayLimit(context_.info(), edge_array_bytes_);
  const uint32_t slice_points = slicePoints(n, o.max_neighbors, limit);
  std::vector<SplitArray> rows;
  for (size_t begin = 0; begin < n; begin += slice_points) {
    rows.emplace_back(context_, std::min<size_t>(slice_points, n - begin) + 1, 4,
                      "crf_graph.offsets");
    if (rows.back().chunks() != 1)
      throw std::invalid_argument("crf graph on the GPU: too many points in one slice");
  }
  const Buffer totals(context_, std::max<size_t>(16, 4 * rows.size()), MemoryUsage::Staging,
                      "crf_graph.totals");

  float mean_scale = 0;  // for "mean", once the kernel sums are known
  double fill_ms = 0;    // device time of a first submission of the fill passes
  const Pipeline& count_pass = pipeline(0, features);
  const uint32_t wg = count_pass.specialization(0);  // its workgroup size
  auto push = [&](size_t slice) {
    const auto first = static_cast<uint32_t>(slice * slice_points);
    return GraphPush{first,
                     static_cast<uint32_t>(std::min<size_t>(slice_points, n - first)),
                     table_mask,
                     static_cast<uint32_t>(o.max_neighbors),
                     normalizationCode(o.normalization),
                     o.neighbor_sampling == NeighborSampling::Strongest ? 1u : 0u,
                     grid.radius * grid.radius,
                     grid.cell,
                     static_cast<float>(1.0 / (2 * theta_p * theta_p)),
                     static_cast<float>(1.0 / (2 * theta_g * theta_g)),
                     mean_scale};
  };
  auto groups = [&](size_t slice) {
    return Grid::linear((push(slice).count + wg - 1) / wg, context_.info());
  };
  // Bindings the count pass does not touch still need a buffer each.
  const Buffer unused(context_, 16, MemoryUsage::Device, "crf_graph.unused");
  auto bindings = [&](const SplitArray& row, const Buffer& index, const Buffer& weight,
                      const Buffer& slot_index, const Buffer& slot_weight) {
    return std::array<Binding, 14>{
        read(position_buffer), read(cell_buffer),       read(order_buffer),
        read(table_buffer),    read(cell_z_buffer),     read(cell_begin_buffer),
        read(feature_buffer),  readWrite(row.chunk(0)), readWrite(index),
        readWrite(weight),     readWrite(degree),       readWrite(graph.row_scale),
        read(slot_index),      read(slot_weight)};
  };
  // With a cap, rows are written once into K slots each and compacted after the scan;
  // without, a count pass sizes them first.
  const bool slotted = o.max_neighbors > 0;
  std::vector<Buffer> slot_index, slot_weight;
  if (slotted)
    for (size_t k = 0; k < rows.size(); ++k) {
      const uint64_t bytes = 4ull * (rows[k].size() - 1) * static_cast<uint64_t>(o.max_neighbors);
      slot_index.emplace_back(context_, bytes, MemoryUsage::Device, "crf_graph.slot_index");
      slot_weight.emplace_back(context_, bytes, MemoryUsage::Device, "crf_graph.slot_weight");
    }

  // The first pass and the scans: row lengths, then offsets and each slice's edge count.
  Recorder counting(context_);
  counting.timestamp("start");
  for (size_t k = 0; k < rows.size(); ++k) {
    counting.fill(rows[k].chunk(0), 0);  // the entry past the last row stays 0 for the scan
    const GraphPush p = push(k);
    if (slotted) {
      counting.dispatch(pipeline(3, features),
                        bindings(rows[k], slot_index[k], slot_weight[k], unused, unused),
                        asBytes(p), groups(k));
    } else {
      counting.dispatch(count_pass, bindings(rows[k], unused, unused, unused, unused), asBytes(p),
                        groups(k));
    }
    scan_.record(counting, rows[k], &totals, 4 * k);
  }
  counting.timestamp("count");
  counting.submitAndWait();
  std::vector<uint32_t> edges(rows.size(), 0);
  if (!rows.empty()) totals.download(std::as_writable_bytes(std::span<uint32_t>(edges)));

  for (size_t k = 0; k < rows.size(); ++k) {
    if (4ull * edges[k] > limit)
      throw std::invalid_argument("crf graph on the GPU: " + std::to_string(edges[k]) +
                                  " edges exceed one storage binding; cap max_neighbors");
    graph.slices.push_back(GraphSlice{static_cast<uint32_t>(k * slice_points),
                                      static_cast<uint32_t>(rows[k].size() - 1), std::move(rows[k]),
                                      Buffer(context_, std::max<uint64_t>(16, 4ull * edges[k]),
                                             MemoryUsage::Device, "crf_graph.index"),
                                      Buffer(context_, std::max<uint64_t>(16, 4ull * edges[k]),
                                             MemoryUsage::Device, "crf_graph.weight"),
                                      edges[k]});
    graph.edges += edges[k];
  }
  // Every slice's rows and degrees first: the symmetric normalisation reads neighbours', the
  // mean one all of them.
  Recorder filling(context_);
  filling.timestamp("start");
  for (size_t k = 0; k < graph.slices.size(); ++k) {
    const GraphSlice& slice = graph.slices[k];
    const GraphPush p = push(k);
    if (slotted) {
      filling.dispatch(
          pipeline(4, features),
          bindings(slice.offset, slice.index, slice.weight, slot_index[k], slot_weight[k]),
          asBytes(p), groups(k));
    } else {
      filling.dispatch(pipeline(1, features),
                       bindings(slice.offset, slice.index, slice.weight, unused, unused),
                       asBytes(p), groups(k));
    }
  }
  filling.timestamp("fill");
  if (o.normalization == Normalization::Mean && n > 0) {
    filling.submitAndWait();
    fill_ms = filling.totalMs();
    std::vector<float> degrees(n);
    degree.downloadSpan(std::span<float>(degrees));
    double sum = 0;
    for (float d : degrees) sum += d;
    mean_scale = sum > 0 ? static_cast<float>(n / sum) : 0.0f;
    filling.timestamp("start");
  }
  for (size_t k = 0; k < graph.slices.size(); ++k) {
    const GraphSlice& slice = graph.slices[k];
    const GraphPush p = push(k);
    filling.dispatch(pipeline(2, features),
                     bindings(slice.offset, slice.index, slice.weight, unused, unused), asBytes(p),
                     groups(k));
  }
  filling.timestamp("normalise");
  filling.submitAndWait();
  if (gpu_ms != nullptr) *gpu_ms = counting.totalMs() + fill_ms + filling.totalMs();
  return graph;
}

}  // namespace semap::gpu::crf
