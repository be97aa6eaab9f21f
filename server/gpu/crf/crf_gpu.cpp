#include "gpu/crf/crf_gpu.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <stdexcept>

#include "gpu/context.h"
#include "gpu/recorder.h"
#include "shaders/crf_iterate.h"

namespace semap::gpu::crf {
namespace {

// Must match `Push` in shaders/crf_iterate.comp.
struct IteratePush {
  uint32_t first, count;  // the slice's points
  float w1, w2;
};

// The longest row: graphs from the host are sliced for it.
uint32_t maxRow(const NeighbourGraph& g) {
  uint32_t longest = 1;
  for (size_t i = 0; i + 1 < g.offset.size(); ++i)
    longest = std::max(longest, g.offset[i + 1] - g.offset[i]);
  return longest;
}

// One point per thread; each thread holds 3 x M floats, so workgroups stay small.
constexpr uint32_t kWorkgroupSize = 64;

}  // namespace

CrfGpu::CrfGpu(Context& context, int classes, const CrfOptions& options, uint64_t edge_array_bytes)
    : context_(context),
      classes_(classes),
      options_(options),
      edge_array_bytes_(edge_array_bytes),
      workgroup_size_(std::min(kWorkgroupSize, context.info().max_workgroup_invocations)) {
  options_.validate(classes);
  if (classes < 1 || classes > 64) throw std::invalid_argument("crf: classes must be in [1, 64]");
  // The update for the graphs CrfGraphBuilderGpu makes with these options (slotted when
  // capped), compiled now rather than in the first run (a shader compile: tenths of a second).
  const auto stride = static_cast<uint32_t>(
      options_.radius_sigmas > 0 && options_.max_neighbours > 0 ? options_.max_neighbours : 0);
  pipeline(stride, stride);
}

const Pipeline& CrfGpu::pipeline(uint32_t stride1, uint32_t stride2) {
  std::unique_ptr<Pipeline>& slot = pipelines_[{stride1, stride2}];
  if (!slot)
    slot = std::make_unique<Pipeline>(
        context_, PipelineDesc{"crf_iterate",
                               crf_iterate,
                               12,
                               sizeof(IteratePush),
                               {workgroup_size_, static_cast<uint32_t>(classes_),
                                options_.compat.empty() ? 1u : 0u, stride1, stride2}});
  return *slot;
}

std::vector<float> CrfGpu::run(const CrfInput& in, const NeighbourGraph& smoothness,
                               const NeighbourGraph& semantic, CrfTimings* timings) {
  const size_t n = in.size();
  if (smoothness.offset.size() != n + 1 || semantic.offset.size() != n + 1)
    throw std::invalid_argument("crf: neighbour graphs do not match the input");
  if (n == 0) return {};
  checkSize(n);
  const auto start = std::chrono::steady_clock::now();
  const uint32_t slice =
      slicePoints(n, static_cast<int>(std::max(maxRow(smoothness), maxRow(semantic))),
                  edgeArrayLimit(context_.info(), edge_array_bytes_));
  const DeviceGraph g1 = DeviceGraph::upload(context_, smoothness, slice);
  const DeviceGraph g2 = DeviceGraph::upload(context_, semantic, slice);
  const double upload_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  std::vector<float> q = run(in, g1, g2, timings);
  if (timings != nullptr) timings->upload_ms += upload_ms;
  return q;
}

void CrfGpu::checkSize(size_t n) const {
  const size_t m = static_cast<size_t>(classes_);
  if (n * ((m + 3) / 4) * 16 > edgeArrayLimit(context_.info(), 0))
    throw std::invalid_argument("crf: " + std::to_string(n) + " points of " + std::to_string(m) +
                                " classes exceed one storage binding for Q; run the CRF on "
                                "parts of the map");
}

std::vector<float> CrfGpu::run(const CrfInput& in, const DeviceGraph& smoothness,
                               const DeviceGraph& semantic, CrfTimings* timings) {
  if (in.classes != classes_ || in.probability.size() != in.size() * size_t(classes_))
    throw std::invalid_argument("crf: input does not match the op's class count");
  checkSize(in.size());
  const auto start = std::chrono::steady_clock::now();
  const DeviceCloud cloud = DeviceCloud::upload(context_, in);
  const double upload_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  const Buffer q = run(cloud, smoothness, semantic, timings);
  if (timings != nullptr) timings->upload_ms = upload_ms;
  return download(q, cloud.points, cloud.classes);
}

std::vector<float> CrfGpu::download(const Buffer& q, uint32_t points, uint32_t classes) {
  const size_t m = classes, stride = DeviceCloud::stride(classes);
  std::vector<float> padded(points * stride), result(points * m);
  if (points == 0) return result;
  q.downloadSpan(std::span<float>(padded));
  for (size_t i = 0; i < points; ++i) std::copy_n(&padded[i * stride], m, &result[i * m]);
  return result;
}

Buffer CrfGpu::run(const DeviceCloud& cloud, const DeviceGraph& smoothness,
                   const DeviceGraph& semantic, CrfTimings* timings) {
  const size_t n = cloud.points;
  const size_t m = static_cast<size_t>(classes_);
  if (cloud.classes != m) throw std::invalid_argument("crf: cloud does not match the op's classes");
  if (smoothness.points() != n || semantic.points() != n ||
      smoothness.slices.size() != semantic.slices.size())
    throw std::invalid_argument("crf: neighbour graphs do not match the input");
  for (size_t k = 0; k < smoothness.slices.size(); ++k)
    if (smoothness.slices[k].begin != semantic.slices[k].begin ||
        smoothness.slices[k].count != semantic.slices[k].count ||
        smoothness.slices[k].stride != smoothness.slices[0].stride ||
        semantic.slices[k].stride != semantic.slices[0].stride)
      throw std::invalid_argument("crf: the two kernels' graphs are sliced differently");
  checkSize(n);
  const size_t stride = cloud.stride();
  std::vector<float> compat(m * stride, 0.0f);
  for (size_t l = 0; l < options_.compat.size(); ++l)
    for (size_t c = 0; c < m; ++c)
      compat[l * stride + c] = static_cast<float>(options_.compat[l][c]);
  const Buffer compat_buffer = uploadBuffer(context_, compat, "crf.compat");
  const uint64_t bytes = std::max<uint64_t>(16, n * stride * 4);
  Buffer q[2] = {Buffer(context_, bytes, MemoryUsage::Device, "crf.q0"),
                 Buffer(context_, bytes, MemoryUsage::Device, "crf.q1")};

  const Pipeline& iterate = smoothness.slices.empty()
                                ? pipeline(0, 0)
                                : pipeline(smoothness.slices[0].stride, semantic.slices[0].stride);
  Recorder recorder(context_);
  recorder.timestamp("start");
  if (n > 0) recorder.copy(cloud.probability, 0, q[0], 0, n * stride * 4);
  for (int it = 0; it < options_.iterations; ++it) {
    const Buffer& from = q[it % 2];
    const Buffer& to = q[(it + 1) % 2];
    for (size_t k = 0; k < smoothness.slices.size(); ++k) {
      const GraphSlice& s1 = smoothness.slices[k];
      const GraphSlice& s2 = semantic.slices[k];
      const IteratePush push{s1.begin, s1.count, static_cast<float>(options_.w1),
                             static_cast<float>(options_.w2)};
      recorder.dispatch(
          iterate,
          {read(cloud.log_p), read(from), write(to), read(s1.offset.chunk(0)), read(s1.index),
           read(s1.weight), read(smoothness.row_scale), read(s2.offset.chunk(0)), read(s2.index),
           read(s2.weight), read(semantic.row_scale), read(compat_buffer)},
          push, Grid::linear((s1.count + workgroup_size_ - 1) / workgroup_size_, context_.info()));
    }
  }
  recorder.timestamp("iterations");
  recorder.submitAndWait();
  if (timings != nullptr) timings->iterations_ms = recorder.totalMs();
  return std::move(q[options_.iterations % 2]);
}

}  // namespace semap::gpu::crf
