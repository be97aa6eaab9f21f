#include "gpu/ops/fusion_cpu.h"

#include <algorithm>
#include <atomic>
#include <stdexcept>
#include <string>

#include "core/parallel.h"
#include "gpu/ops/fusion_point.h"

namespace semap::gpu {
namespace {

template <typename T>
T* mappedAs(const Buffer& buffer) {
  return reinterpret_cast<T*>(buffer.mapped());
}

}  // namespace

bool fusableOnCpu(const FusionPoints& p, const FusionObservation& v) {
  for (const Buffer* b : {p.position, p.log_probability, p.label, p.confidence, v.inverse_depth,
                          v.inverse_depth_sigma, v.scores, v.log_table})
    if (b == nullptr || !b->hostVisible()) return false;
  return true;
}

uint64_t fuseLabelsCpu(const FusionPoints& p, const FusionObservation& v,
                       std::span<const FusionRun> runs) {
  if (!fusableOnCpu(p, v))
    throw std::invalid_argument("fusion on the CPU: a buffer is not mapped to the host");
  const uint64_t m = v.classes;
  const uint64_t pixels = uint64_t{v.width} * v.height;
  if (p.position->size() < 16ull * p.count || p.log_probability->size() < 4 * m * p.count ||
      p.label->size() < 4ull * p.count || p.confidence->size() < 4ull * p.count ||
      v.inverse_depth->size() < 4 * pixels || v.inverse_depth_sigma->size() < 4 * pixels ||
      v.scores->size() < pixels * m || v.log_table->size() < 256 * 4)
    throw std::invalid_argument("fusion on the CPU: buffers smaller than stated");
  for (const FusionRun& run : runs)
    if (uint64_t{run.first} + run.count > p.count)
      throw std::invalid_argument("fusion on the CPU: run [" + std::to_string(run.first) + ", +" +
                                  std::to_string(run.count) + ") beyond the block's " +
                                  std::to_string(p.count) + " points");
  const fusion::ObserverView observer{mappedAs<const float>(*v.inverse_depth),
                                      mappedAs<const float>(*v.inverse_depth_sigma),
                                      mappedAs<const uint8_t>(*v.scores),
                                      mappedAs<const float>(*v.log_table),
                                      v.width,
                                      v.height,
                                      v.classes,
                                      v.fx,
                                      v.fy,
                                      v.cx,
                                      v.cy,
                                      v.near,
                                      v.occlusion_sigmas};
  const auto* position = mappedAs<const float>(*p.position);
  auto* log_probability = mappedAs<float>(*p.log_probability);
  auto* label = mappedAs<uint32_t>(*p.label);
  auto* confidence = mappedAs<float>(*p.confidence);
  std::atomic<uint64_t> observed{0};
  // The runs a view sees cluster in the list (the keyframes near it), so each of the parts
  // that threads share takes every kParts-th run: their work evens out.
  constexpr size_t kParts = 64;
  parallelFor(std::min(kParts, runs.size()), [&](size_t begin, size_t end) {
    uint64_t seen = 0;
    for (size_t part = begin; part < end; ++part)
      for (size_t r = part; r < runs.size(); r += kParts) {
        const FusionRun& run = runs[r];
        for (uint64_t i = run.first; i < uint64_t{run.first} + run.count; ++i)
          seen += fusion::fusePoint(&position[4 * i], run.observer_from_keyframe.data(), observer,
                                    &log_probability[i * m], label[i], confidence[i]);
      }
    observed += seen;
  });
  return observed;
}

}  // namespace semap::gpu
