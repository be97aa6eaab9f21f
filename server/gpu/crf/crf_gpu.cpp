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

struct IteratePush {
  uint32_t count;
  float w1, w2;
};

// One point per thread; each thread holds 3 x M floats, so workgroups stay small.
constexpr uint32_t kWorkgroupSize = 64;

}  // namespace

CrfGpu::CrfGpu(Context& context, int classes, const CrfOptions& options)
    : context_(context),
      classes_(classes),
      options_(options),
      workgroup_size_(std::min(kWorkgroupSize, context.info().max_workgroup_invocations)) {
  options_.validate(classes);
  if (classes < 1 || classes > 64) throw std::invalid_argument("crf: classes must be in [1, 64]");
  pipeline_ = std::make_unique<Pipeline>(
      context, PipelineDesc{"crf_iterate",
                            crf_iterate,
                            12,
                            sizeof(IteratePush),
                            {workgroup_size_, static_cast<uint32_t>(classes),
                             options_.compat.empty() ? 1u : 0u}});
}

DeviceGraph DeviceGraph::upload(Context& context, const NeighborGraph& g) {
  SplitArray offset(context, g.offset.size(), 4, "crf.offset");
  if (offset.chunks() != 1)
    throw std::invalid_argument("crf: too many points for one storage binding");
  offset.uploadSpan(std::span<const uint32_t>(g.offset));
  return DeviceGraph{std::move(offset), uploadBuffer(context, g.index, "crf.index"),
                     uploadBuffer(context, g.weight, "crf.weight"),
                     uploadBuffer(context, g.row_scale, "crf.row_scale"),
                     static_cast<uint32_t>(g.index.size())};
}

NeighborGraph DeviceGraph::download() const {
  NeighborGraph g;
  const size_t n = offset.size() - 1;
  g.offset.resize(n + 1);
  offset.downloadSpan(std::span<uint32_t>(g.offset));
  g.index.resize(edges);
  g.weight.resize(edges);
  g.row_scale.resize(n);
  if (edges > 0) {
    index.downloadSpan(std::span<uint32_t>(g.index));
    weight.downloadSpan(std::span<float>(g.weight));
  }
  if (n > 0) row_scale.downloadSpan(std::span<float>(g.row_scale));
  return g;
}

std::vector<float> CrfGpu::run(const CrfInput& in, const NeighborGraph& smoothness,
                               const NeighborGraph& semantic, CrfTimings* timings) {
  const size_t n = in.size();
  if (smoothness.offset.size() != n + 1 || semantic.offset.size() != n + 1)
    throw std::invalid_argument("crf: neighbour graphs do not match the input");
  if (n == 0) return {};
  checkSize(in, std::max(smoothness.index.size(), semantic.index.size()));
  const auto start = std::chrono::steady_clock::now();
  const DeviceGraph g1 = DeviceGraph::upload(context_, smoothness);
  const DeviceGraph g2 = DeviceGraph::upload(context_, semantic);
  const double upload_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  std::vector<float> q = run(in, g1, g2, timings);
  if (timings != nullptr) timings->upload_ms += upload_ms;
  return q;
}

void CrfGpu::checkSize(const CrfInput& in, size_t edges) const {
  const size_t n = in.size();
  const size_t m = static_cast<size_t>(classes_);
  if (in.classes != classes_ || in.probability.size() != n * m)
    throw std::invalid_argument("crf: input does not match the op's class count");
  const uint64_t limit = context_.info().max_storage_buffer_range;
  if (n * (m + 3) / 4 * 16 > limit || edges * 4 > limit)
    throw std::invalid_argument(
        "crf: " + std::to_string(n) + " points of " + std::to_string(m) + " classes with " +
        std::to_string(edges) +
        " edges exceed one storage binding; run the CRF on parts of the map");
}

std::vector<float> CrfGpu::run(const CrfInput& in, const DeviceGraph& smoothness,
                               const DeviceGraph& semantic, CrfTimings* timings) {
  const size_t n = in.size();
  const size_t m = static_cast<size_t>(classes_);
  if (smoothness.offset.size() != n + 1 || semantic.offset.size() != n + 1)
    throw std::invalid_argument("crf: neighbour graphs do not match the input");
  if (n == 0) return {};
  checkSize(in, std::max(smoothness.edges, semantic.edges));
  const auto start = std::chrono::steady_clock::now();
  // Rows padded to whole vec4 groups (shaders/crf_iterate.comp): Q = 0, log P = -1e30.
  const size_t stride = (m + 3) / 4 * 4;
  std::vector<float> log_p(n * stride, -1e30f), q0(n * stride, 0.0f);
  for (size_t i = 0; i < n; ++i)
    for (size_t c = 0; c < m; ++c) {
      const float p = in.probability[i * m + c];
      q0[i * stride + c] = p;
      log_p[i * stride + c] = std::log(std::max(p, 1e-30f));
    }
  std::vector<float> compat(m * stride, 0.0f);
  for (size_t l = 0; l < options_.compat.size(); ++l)
    for (size_t c = 0; c < m; ++c)
      compat[l * stride + c] = static_cast<float>(options_.compat[l][c]);
  const Buffer log_p_buffer = uploadBuffer(context_, log_p, "crf.log_p");
  Buffer q[2] = {uploadBuffer(context_, q0, "crf.q0"),
                 Buffer(context_, n * stride * 4, MemoryUsage::Device, "crf.q1")};
  const Buffer compat_buffer = uploadBuffer(context_, compat, "crf.compat");
  const auto uploaded = std::chrono::steady_clock::now();

  Recorder recorder(context_);
  recorder.timestamp("start");
  const IteratePush push{static_cast<uint32_t>(n), static_cast<float>(options_.w1),
                         static_cast<float>(options_.w2)};
  const Grid grid = Grid::linear((n + workgroup_size_ - 1) / workgroup_size_, context_.info());
  for (int it = 0; it < options_.iterations; ++it) {
    const Buffer& from = q[it % 2];
    const Buffer& to = q[(it + 1) % 2];
    recorder.dispatch(*pipeline_,
                      {read(log_p_buffer), read(from), write(to), read(smoothness.offset.chunk(0)),
                       read(smoothness.index), read(smoothness.weight), read(smoothness.row_scale),
                       read(semantic.offset.chunk(0)), read(semantic.index), read(semantic.weight),
                       read(semantic.row_scale), read(compat_buffer)},
                      push, grid);
  }
  recorder.timestamp("iterations");
  recorder.submitAndWait();
  std::vector<float> padded(n * stride), result(n * m);
  q[options_.iterations % 2].downloadSpan(std::span<float>(padded));
  for (size_t i = 0; i < n; ++i) std::copy_n(&padded[i * stride], m, &result[i * m]);
  if (timings != nullptr) {
    timings->upload_ms = std::chrono::duration<double, std::milli>(uploaded - start).count();
    timings->iterations_ms = recorder.totalMs();
  }
  return result;
}

}  // namespace semap::gpu::crf
