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
                            11,
                            sizeof(IteratePush),
                            {workgroup_size_, static_cast<uint32_t>(classes),
                             options_.compat.empty() ? 1u : 0u}});
}

std::vector<float> CrfGpu::run(const CrfInput& in, const NeighborGraph& smoothness,
                               const NeighborGraph& semantic, CrfTimings* timings) {
  const size_t n = in.size();
  const size_t m = static_cast<size_t>(classes_);
  if (in.classes != classes_ || in.probability.size() != n * m)
    throw std::invalid_argument("crf: input does not match the op's class count");
  if (smoothness.offset.size() != n + 1 || semantic.offset.size() != n + 1)
    throw std::invalid_argument("crf: neighbour graphs do not match the input");
  if (n == 0) return {};
  if (n * m * 4 > context_.info().max_storage_buffer_range ||
      std::max(smoothness.index.size(), semantic.index.size()) * 4 >
          context_.info().max_storage_buffer_range)
    throw std::invalid_argument(
        "crf: " + std::to_string(n) +
        " points exceed one storage binding; splitting is not implemented yet");
  const auto start = std::chrono::steady_clock::now();
  std::vector<float> log_p(n * m);
  for (size_t i = 0; i < log_p.size(); ++i)
    log_p[i] = std::log(std::max(in.probability[i], 1e-30f));
  std::vector<float> scale(2 * n);
  for (size_t i = 0; i < n; ++i) {
    scale[2 * i] = smoothness.row_scale[i];
    scale[2 * i + 1] = semantic.row_scale[i];
  }
  std::vector<float> compat;
  for (const auto& row : options_.compat)
    for (double v : row) compat.push_back(static_cast<float>(v));
  const Buffer log_p_buffer = uploadBuffer(context_, log_p, "crf.log_p");
  Buffer q[2] = {uploadBuffer(context_, in.probability, "crf.q0"),
                 Buffer(context_, n * m * 4, MemoryUsage::Device, "crf.q1")};
  const Buffer offset1 = uploadBuffer(context_, smoothness.offset, "crf.offset1");
  const Buffer index1 = uploadBuffer(context_, smoothness.index, "crf.index1");
  const Buffer weight1 = uploadBuffer(context_, smoothness.weight, "crf.weight1");
  const Buffer offset2 = uploadBuffer(context_, semantic.offset, "crf.offset2");
  const Buffer index2 = uploadBuffer(context_, semantic.index, "crf.index2");
  const Buffer weight2 = uploadBuffer(context_, semantic.weight, "crf.weight2");
  const Buffer scale_buffer = uploadBuffer(context_, scale, "crf.row_scale");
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
    recorder.dispatch(
        *pipeline_,
        {read(log_p_buffer), read(from), write(to), read(offset1), read(index1), read(weight1),
         read(offset2), read(index2), read(weight2), read(scale_buffer), read(compat_buffer)},
        push, grid);
  }
  recorder.timestamp("iterations");
  recorder.submitAndWait();
  std::vector<float> result(n * m);
  q[options_.iterations % 2].downloadSpan(std::span<float>(result));
  if (timings != nullptr) {
    timings->upload_ms = std::chrono::duration<double, std::milli>(uploaded - start).count();
    timings->iterations_ms = recorder.totalMs();
  }
  return result;
}

}  // namespace semap::gpu::crf
