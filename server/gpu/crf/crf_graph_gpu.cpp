#include "gpu/crf/crf_graph_gpu.h"

#include <bit>
#include <stdexcept>

#include "gpu/buffer.h"
#include "gpu/context.h"
#include "gpu/recorder.h"
#include "gpu/split_array.h"
#include "shaders/crf_graph.h"

namespace semap::gpu::crf {
namespace {

// Must match `Push` in shaders/crf_graph.comp.
struct GraphPush {
  uint32_t count, table_mask, keep;
  float radius2, inv_2_theta_p2, inv_2_theta_g2;
};

// One point per thread; threads loop over many candidates, so small workgroups balance.
constexpr uint32_t kWorkgroupSize = 64;

// Must match tableSlot in shaders/crf_graph.comp.
uint32_t tableSlot(uint32_t high, uint32_t low, uint32_t mask) {
  return (low * 0x9E3779B1u ^ high * 0x85EBCA77u) & mask;
}

}  // namespace

CrfGraphBuilderGpu::CrfGraphBuilderGpu(Context& context)
    : context_(context), scan_(context, ElementType::U32) {}

const Pipeline& CrfGraphBuilderGpu::pipeline(uint32_t mode, uint32_t features) {
  std::unique_ptr<Pipeline>& slot = pipelines_[{mode, features}];
  if (!slot) {
    const uint32_t wg = std::min(kWorkgroupSize, context_.info().max_workgroup_invocations);
    slot = std::make_unique<Pipeline>(
        context_, PipelineDesc{"crf_graph", crf_graph, 9, sizeof(GraphPush), {wg, mode, features}});
  }
  return *slot;
}

NeighborGraph CrfGraphBuilderGpu::build(const CrfInput& in, const CrfOptions& o, int kernel,
                                        double* gpu_ms) {
  if (o.neighbor_sampling != NeighborSampling::Stratified && o.max_neighbors > 0)
    throw std::invalid_argument(
        "crf graph on the GPU: only stratified sampling (or all neighbours)");
  if (!(o.radius_sigmas > 0))
    throw std::invalid_argument("crf graph on the GPU: needs radius_sigmas > 0");
  const size_t n = in.size();
  const double theta_p = kernel == 1 ? o.theta_pn : o.theta_ps;
  const double theta_g = kernel == 1 ? o.theta_n : o.theta_s;
  const double radius = o.radius_sigmas * theta_p;
  const uint32_t features = kernel == 1 ? 3u : static_cast<uint32_t>(in.classes);
  if (n == 0) {
    std::vector<std::vector<std::pair<float, uint32_t>>> none;
    return finalizeGraph(none, o);
  }
  if (n * features * 4 > context_.info().max_storage_buffer_range)
    throw std::invalid_argument("crf graph on the GPU: features exceed one storage binding");

  // Host: the cell grid and its hash table (twice as many slots as cells).
  const CellGrid grid = buildCellGrid(in.position, radius);
  const uint32_t slots = std::bit_ceil(static_cast<uint32_t>(2 * grid.cells.size() + 1));
  std::vector<uint32_t> table(4 * size_t{slots}, 0);
  for (uint32_t s = 0; s < slots; ++s) table[4 * s] = 0xffffffffu;
  for (const auto& [key, range] : grid.cells) {
    const auto high = static_cast<uint32_t>(static_cast<uint64_t>(key) >> 32);
    const auto low = static_cast<uint32_t>(static_cast<uint64_t>(key));
    uint32_t s = tableSlot(high, low, slots - 1);
    while (table[4 * s] != 0xffffffffu) s = (s + 1) & (slots - 1);
    table[4 * s] = high, table[4 * s + 1] = low, table[4 * s + 2] = range.first,
              table[4 * s + 3] = range.second;
  }
  std::vector<float> position(4 * n);
  std::vector<int32_t> cells(4 * n, 0);
  std::vector<float> feature(n * features);
  for (size_t i = 0; i < n; ++i) {
    for (int a = 0; a < 3; ++a) {
      position[4 * i + a] = in.position[i][a];
      cells[4 * i + a] = grid.cell_of[i][a];
    }
    for (uint32_t f = 0; f < features; ++f)
      feature[i * features + f] = kernel == 1 ? in.normal[i][f] : in.probability[i * features + f];
  }
  const Buffer position_buffer = uploadBuffer(context_, position, "crf_graph.position");
  const Buffer cell_buffer = uploadBuffer(context_, cells, "crf_graph.cells");
  const Buffer order_buffer = uploadBuffer(context_, grid.order, "crf_graph.order");
  const Buffer table_buffer = uploadBuffer(context_, table, "crf_graph.table");
  const Buffer feature_buffer = uploadBuffer(context_, feature, "crf_graph.features");
  const Buffer candidates(context_, 4 * n, MemoryUsage::Device, "crf_graph.candidates");
  SplitArray row_length(context_, n + 1, 4, "crf_graph.offsets");
  if (row_length.chunks() != 1)
    throw std::invalid_argument("crf graph on the GPU: too many points for one binding");
  const Buffer total(context_, 4, MemoryUsage::Staging, "crf_graph.total");

  const Pipeline& count_pass = pipeline(0, features);
  const Pipeline& fill_pass = pipeline(1, features);
  const uint32_t wg = count_pass.specialization(0);  // its workgroup size
  const GraphPush push{static_cast<uint32_t>(n),
                       slots - 1,
                       static_cast<uint32_t>(o.max_neighbors),
                       static_cast<float>(radius * radius),
                       static_cast<float>(1.0 / (2 * theta_p * theta_p)),
                       static_cast<float>(1.0 / (2 * theta_g * theta_g))};
  const Grid groups = Grid::linear((n + wg - 1) / wg, context_.info());
  // Placeholders for the bindings a pass does not use (every binding must name a buffer).
  const Buffer dummy(context_, 16, MemoryUsage::Device, "crf_graph.unused");

  Recorder first(context_);
  first.timestamp("start");
  first.dispatch(count_pass,
                 {read(position_buffer), read(cell_buffer), read(order_buffer), read(table_buffer),
                  read(feature_buffer), write(candidates), read(dummy), write(dummy), write(dummy)},
                 push, groups);
  first.timestamp("count");
  first.submitAndWait();
  // Row lengths: min(candidates, keep) — a tiny host pass keeps the shader to two modes.
  std::vector<uint32_t> counts(n);
  candidates.downloadSpan(std::span<uint32_t>(counts));
  std::vector<uint32_t> lengths(n + 1, 0);
  for (size_t i = 0; i < n; ++i)
    lengths[i] = o.max_neighbors > 0
                     ? std::min<uint32_t>(counts[i], static_cast<uint32_t>(o.max_neighbors))
                     : counts[i];
  row_length.uploadSpan(std::span<const uint32_t>(lengths));

  Recorder second(context_);
  second.timestamp("start");
  scan_.record(second, row_length, &total);
  second.submitAndWait();
  uint32_t edges = 0;
  total.downloadSpan(std::span<uint32_t>(&edges, 1));
  const Buffer index_buffer(context_, std::max<uint64_t>(16, 4ull * edges), MemoryUsage::Device,
                            "crf_graph.index");
  const Buffer weight_buffer(context_, std::max<uint64_t>(16, 4ull * edges), MemoryUsage::Device,
                             "crf_graph.weight");
  Recorder third(context_);
  third.timestamp("start");
  third.dispatch(fill_pass,
                 {read(position_buffer), read(cell_buffer), read(order_buffer), read(table_buffer),
                  read(feature_buffer), readWrite(candidates), read(row_length.chunk(0)),
                  write(index_buffer), write(weight_buffer)},
                 push, groups);
  third.timestamp("fill");
  third.submitAndWait();
  if (gpu_ms != nullptr) *gpu_ms = first.totalMs() + second.totalMs() + third.totalMs();

  std::vector<uint32_t> offsets(n + 1), index(edges);
  std::vector<float> weight(edges);
  row_length.downloadSpan(std::span<uint32_t>(offsets));
  if (edges > 0) {
    index_buffer.downloadSpan(std::span<uint32_t>(index));
    weight_buffer.downloadSpan(std::span<float>(weight));
  }
  std::vector<std::vector<std::pair<float, uint32_t>>> lists(n);
  for (size_t i = 0; i < n; ++i)
    for (uint32_t e = offsets[i]; e < offsets[i + 1]; ++e)
      lists[i].emplace_back(weight[e], index[e]);
  return finalizeGraph(lists, o);
}

}  // namespace semap::gpu::crf
