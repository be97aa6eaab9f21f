// One map point's label fusion, as shaders/fuse_labels.comp computes it: the same float
// operations in the same order, so that the C++ reference (gpu/reference.h) and the C++
// path on all cores (fusion_cpu.h) give the shader's log-probabilities and labels bit for
// bit. Include it only from files compiled with -ffp-contract=off (gpu/CMakeLists.txt): a
// fused multiply-add would round differently from the shader's `precise` expressions.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>

namespace semap::gpu::fusion {

// What one observing keyframe's fusion reads, as plain memory.
struct ObserverView {
  const float* inverse_depth = nullptr;        // per pixel; <= 0 where unknown
  const float* inverse_depth_sigma = nullptr;  // per pixel
  const uint8_t* scores = nullptr;             // H x W x M
  const float* log_table = nullptr;            // 256 (gpu::logScoreTable)
  uint32_t width = 0, height = 0, classes = 0;
  float fx = 0, fy = 0, cx = 0, cy = 0, near = 0, occlusion_sigmas = 0;
};

// floor(numerator / z) exactly (see exactFloorDiv in shaders/fuse_labels.comp).
inline int exactFloorDiv(float numerator, float z) {
  int i = static_cast<int>(std::floor(numerator / z));
  for (int step = 0; step < 4 && static_cast<float>(i) * z > numerator; ++step) --i;
  for (int step = 0; step < 4 && static_cast<float>(i + 1) * z <= numerator; ++step) ++i;
  return i;
}

// Fuses the view's scores into the point at `x` (its keyframe's frame; `t`: 12 floats, the
// keyframe's transform into the observer's camera, row-major) when the view sees it: in front,
// inside the image, not hidden behind the observer's depth. Returns whether it did.
inline bool fusePoint(const float* x, const float* t, const ObserverView& view, float* logp,
                      uint32_t& label, float& confidence) {
  const float cx = t[0] * x[0] + t[1] * x[1] + t[2] * x[2] + t[3];
  const float cy = t[4] * x[0] + t[5] * x[1] + t[6] * x[2] + t[7];
  const float cz = t[8] * x[0] + t[9] * x[1] + t[10] * x[2] + t[11];
  if (!(cz > view.near)) return false;
  const int u = exactFloorDiv(view.fx * cx + (view.cx + 0.5f) * cz, cz);
  const int v = exactFloorDiv(view.fy * cy + (view.cy + 0.5f) * cz, cz);
  if (u < 0 || v < 0 || u >= static_cast<int>(view.width) || v >= static_cast<int>(view.height))
    return false;
  const size_t pixel = static_cast<size_t>(v) * view.width + static_cast<size_t>(u);
  const float d = view.inverse_depth[pixel];
  if (d > 0.0f) {
    const float disagreement = std::abs(cz * d - 1.0f);
    const float allowed = view.occlusion_sigmas * view.inverse_depth_sigma[pixel] * cz;
    if (disagreement > allowed) return false;
  }
  const uint32_t m = view.classes;
  const uint8_t* scores = &view.scores[pixel * m];
  float best = -3.0e38f;
  for (uint32_t c = 0; c < m; ++c) {
    logp[c] = logp[c] + view.log_table[scores[c]];
    best = std::max(best, logp[c]);
  }
  uint32_t best_class = 0;
  bool found = false;
  float sum = 0.0f;
  for (uint32_t c = 0; c < m; ++c) {
    logp[c] = logp[c] - best;
    if (!found && logp[c] == 0.0f) {
      best_class = c;
      found = true;
    }
    sum += std::exp(logp[c]);
  }
  label = best_class;
  confidence = 1.0f / sum;
  return true;
}

}  // namespace semap::gpu::fusion
