#include "gpu/crf/crf_graph_gpu.h"

#include <array>
#include <bit>
#include <stdexcept>

#include "gpu/buffer.h"
#include "gpu/context.h"
#include "gpu/crf/cell_grid.h"
#include "gpu/crf/cell_grid_gpu.h"
#include "gpu/recorder.h"
#include "gpu/split_array.h"
#include "shaders/crf_graph.h"

namespace semap::gpu::crf {
namespace {

// Must match `Push` in shaders/crf_graph.comp.
struct GraphPush {
  uint32_t first, count;  // the slice's points (gpu/crf/device_graph.h)
  uint32_t keep, normalisation;
  float radius2, cell, inv_2_theta_p2, inv_2_theta_g2;
  float mean_scale;  // "mean": points / sum of all rows' kernel sums (set before MODE 2)
};

// One point per thread; threads loop over many candidates, so small workgroups balance.
constexpr uint32_t kWorkgroupSize = 64;

uint32_t normalisationCode(Normalisation n) {
  switch (n) {
    case Normalisation::None:
      return 0;
    case Normalisation::Symmetric:
      return 1;
    case Normalisation::After:
      return 2;
    case Normalisation::Mean:
      return 3;
  }
  return 0;
}

std::span<const std::byte> asBytes(const GraphPush& push) {
  return std::as_bytes(std::span<const GraphPush>(&push, 1));
}

}  // namespace

CrfGraphBuilderGpu::CrfGraphBuilderGpu(Context& context, uint64_t edge_array_bytes, GridBuild grid)
    : context_(context),
      edge_array_bytes_(edge_array_bytes),
      grids_(context, grid),
      scan_(context, ElementType::U32),
      sum_(context, ElementType::U32, ReduceOp::Kind::Sum) {}

const Pipeline& CrfGraphBuilderGpu::pipeline(uint32_t mode, uint32_t features, bool strongest) {
  std::unique_ptr<Pipeline>& slot = pipelines_[{mode, features, strongest}];
  if (!slot) {
    const uint32_t wg = std::min(kWorkgroupSize, context_.info().max_workgroup_invocations);
    slot = std::make_unique<Pipeline>(
        context_,
        PipelineDesc{"crf_graph",
                     crf_graph,
                     11,
                     sizeof(GraphPush),
                     {wg, mode, features, static_cast<uint32_t>(kCellReach), strongest ? 1u : 0u}});
  }
  return *slot;
}

DeviceGraph CrfGraphBuilderGpu::build(const CrfInput& in, const CrfOptions& o, int kernel,
                                      double* gpu_ms) {
  return build(DeviceCloud::upload(context_, in), o, kernel, gpu_ms);
}

// Long because it records one build of the graph on the device: the cloud's buffers, the
// grid's, the push constants and the bindings are shared by the count, fill and normalise
// passes of both paths (capped rows, or counted and scanned ones), in the order they are
// submitted.
DeviceGraph CrfGraphBuilderGpu::build(const DeviceCloud& cloud, const CrfOptions& o, int kernel,
                                      double* gpu_ms) {
  if (!(o.radius_sigmas > 0))
    throw std::invalid_argument("crf graph on the GPU: needs radius_sigmas > 0");
  const size_t n = cloud.points;
  const double theta_p = kernel == 1 ? o.theta_pn : o.theta_ps;
  const double theta_g = kernel == 1 ? o.theta_n : o.theta_s;
  const uint32_t features = kernel == 1 ? 3u : cloud.classes;
  const uint64_t binding = edgeArrayLimit(context_.info(), 0);
  if (n * ((features + 3) / 4) * 16 > binding || n * 16 > binding)
    throw std::invalid_argument("crf graph on the GPU: " + std::to_string(n) +
                                " points exceed one storage binding");

  double grid_ms = 0;
  const DeviceCellGrid grid =
      grids_.build(cloud.position, cloud.points, o.radius_sigmas * theta_p, &grid_ms);
  const Buffer& position_buffer = cloud.position;
  const Buffer& feature_buffer = kernel == 1 ? cloud.normal : cloud.probability;
  const Buffer degree(context_, std::max<size_t>(16, 4 * n), MemoryUsage::Device,
                      "crf_graph.degree");
  DeviceGraph graph;
  graph.row_scale =
      Buffer(context_, std::max<size_t>(16, 4 * n), MemoryUsage::Device, "crf_graph.row_scale");
  const uint64_t limit = edgeArrayLimit(context_.info(), edge_array_bytes_);
  const uint32_t slice_points = slicePoints(n, o.max_neighbours, limit);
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
  double count_ms = 0;   // device time of the count pass (rows without a cap)
  double fill_ms = 0;    // device time of a first submission of the fill passes
  const bool strongest = o.neighbour_sampling == NeighbourSampling::Strongest;
  const Pipeline& count_pass = pipeline(0, features, strongest);
  const uint32_t wg = count_pass.specialization(0);  // its workgroup size
  auto push = [&](size_t slice) {
    const auto first = static_cast<uint32_t>(slice * slice_points);
    return GraphPush{first,
                     static_cast<uint32_t>(std::min<size_t>(slice_points, n - first)),
                     static_cast<uint32_t>(o.max_neighbours),
                     normalisationCode(o.normalisation),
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
  auto bindings = [&](const SplitArray& row, const Buffer& index, const Buffer& weight) {
    return std::array<Binding, 11>{
        read(position_buffer),      read(grid.cell_of),   read(grid.order),
        read(grid.first_cell),      read(feature_buffer), readWrite(row.chunk(0)),
        readWrite(index),           readWrite(weight),    readWrite(degree),
        readWrite(graph.row_scale), read(grid.occupied)};
  };
  // With a cap of K, each row is written once into its K slots and stays there (a slotted
  // slice); without, a count pass and a scan size the rows first.
  const auto keep = static_cast<uint32_t>(o.max_neighbours);
  Recorder filling(context_);
  filling.timestamp("start");
  if (keep > 0) {
    for (size_t k = 0; k < rows.size(); ++k) {
      const GraphPush p = push(k);
      const uint64_t bytes = std::max<uint64_t>(16, 4ull * p.count * keep);
      graph.slices.push_back(
          GraphSlice{p.first, p.count, std::move(rows[k]),
                     Buffer(context_, bytes, MemoryUsage::Device, "crf_graph.index"),
                     Buffer(context_, bytes, MemoryUsage::Device, "crf_graph.weight"), 0, keep});
      const GraphSlice& slice = graph.slices.back();
      filling.fill(slice.offset.chunk(0), 0);  // the entry past the last row stays 0
      filling.dispatch(pipeline(3, features, strongest),
                       bindings(slice.offset, slice.index, slice.weight), asBytes(p), groups(k));
      sum_.record(filling, slice.offset, totals, 4 * k);
    }
  } else {
    // The count pass and the scans: row lengths, then offsets and each slice's edge count.
    Recorder counting(context_);
    counting.timestamp("start");
    for (size_t k = 0; k < rows.size(); ++k) {
      counting.fill(rows[k].chunk(0), 0);  // the entry past the last row stays 0 for the scan
      counting.dispatch(count_pass, bindings(rows[k], unused, unused), asBytes(push(k)), groups(k));
      scan_.record(counting, rows[k], &totals, 4 * k);
    }
    counting.timestamp("count");
    counting.submitAndWait();
    count_ms = counting.totalMs();
    std::vector<uint32_t> edges(rows.size(), 0);
    if (!rows.empty()) totals.download(std::as_writable_bytes(std::span<uint32_t>(edges)));
    for (size_t k = 0; k < rows.size(); ++k) {
      if (4ull * edges[k] > limit)
        throw std::invalid_argument("crf graph on the GPU: " + std::to_string(edges[k]) +
                                    " edges exceed one storage binding; cap max_neighbours");
      const uint64_t bytes = std::max<uint64_t>(16, 4ull * edges[k]);
      graph.slices.push_back(GraphSlice{
          static_cast<uint32_t>(k * slice_points), static_cast<uint32_t>(rows[k].size() - 1),
          std::move(rows[k]), Buffer(context_, bytes, MemoryUsage::Device, "crf_graph.index"),
          Buffer(context_, bytes, MemoryUsage::Device, "crf_graph.weight"), edges[k]});
      graph.edges += edges[k];
      const GraphSlice& slice = graph.slices.back();
      filling.dispatch(pipeline(1, features, strongest),
                       bindings(slice.offset, slice.index, slice.weight), asBytes(push(k)),
                       groups(k));
    }
  }
  filling.timestamp("fill");
  // Every slice's rows and degrees first: the symmetric normalisation reads neighbours', the
  // mean one all of them.
  if (o.normalisation == Normalisation::Mean && n > 0) {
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
    filling.dispatch(pipeline(2, features, strongest),
                     bindings(slice.offset, slice.index, slice.weight), asBytes(push(k)),
                     groups(k));
  }
  filling.timestamp("normalise");
  filling.submitAndWait();
  if (keep > 0 && !graph.slices.empty()) {
    std::vector<uint32_t> edges(graph.slices.size(), 0);
    totals.download(std::as_writable_bytes(std::span<uint32_t>(edges)));
    for (size_t k = 0; k < graph.slices.size(); ++k) {
      graph.slices[k].edges = edges[k];
      graph.edges += edges[k];
    }
  }
  if (gpu_ms != nullptr) *gpu_ms = grid_ms + count_ms + fill_ms + filling.totalMs();
  return graph;
}

}  // namespace semap::gpu::crf
