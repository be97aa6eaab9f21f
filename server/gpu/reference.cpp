#include "gpu/reference.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace semap::gpu::reference {

uint32_t exclusiveScan(std::span<uint32_t> values) {
  uint32_t running = 0;
  for (uint32_t& v : values) {
    const uint32_t x = v;
    v = running;
    running += x;  // unsigned: wraps modulo 2^32, as on the GPU
  }
  return running;
}

double exclusiveScan(std::span<float> values) {
  double running = 0;
  for (float& v : values) {
    const double x = v;
    v = static_cast<float>(running);
    running += x;
  }
  return running;
}

uint32_t reduce(std::span<const uint32_t> values, ReduceOp::Kind kind) {
  switch (kind) {
    case ReduceOp::Kind::Sum: {
      uint32_t sum = 0;
      for (uint32_t v : values) sum += v;
      return sum;
    }
    case ReduceOp::Kind::Min:
      return values.empty() ? std::numeric_limits<uint32_t>::max()
                            : *std::min_element(values.begin(), values.end());
    case ReduceOp::Kind::Max:
      return values.empty() ? 0 : *std::max_element(values.begin(), values.end());
  }
  return 0;
}

double reduce(std::span<const float> values, ReduceOp::Kind kind) {
  switch (kind) {
    case ReduceOp::Kind::Sum: {
      double sum = 0;
      for (float v : values) sum += v;
      return sum;
    }
    case ReduceOp::Kind::Min:
      return values.empty() ? std::numeric_limits<float>::infinity()
                            : *std::min_element(values.begin(), values.end());
    case ReduceOp::Kind::Max:
      return values.empty() ? -std::numeric_limits<float>::infinity()
                            : *std::max_element(values.begin(), values.end());
  }
  return 0;
}

namespace {

// See exactFloorDiv in shaders/fuse_labels.comp.
int exactFloorDiv(float numerator, float z) {
  int i = static_cast<int>(std::floor(numerator / z));
  for (int step = 0; step < 4 && static_cast<float>(i) * z > numerator; ++step) --i;
  for (int step = 0; step < 4 && static_cast<float>(i + 1) * z <= numerator; ++step) ++i;
  return i;
}

}  // namespace

size_t fuseLabels(FusionState& state, const FusionView& view, size_t first) {
  const size_t points = state.keyframe.size();
  const uint32_t m = view.classes;
  const uint32_t keyframes = static_cast<uint32_t>(view.transforms.size() / 12);
  const float cx_half = view.cx + 0.5f, cy_half = view.cy + 0.5f;
  size_t observed = 0;
  for (size_t p = first; p < points; ++p) {
    const uint32_t kf = state.keyframe[p];
    if (kf >= keyframes) continue;
    const float* x = &state.position[4 * p];
    const float* t = &view.transforms[12 * kf];
    // Written as the shader's `precise` expressions: left to right, no contraction
    // (this file is compiled with -ffp-contract=off).
    const float cx = t[0] * x[0] + t[1] * x[1] + t[2] * x[2] + t[3];
    const float cy = t[4] * x[0] + t[5] * x[1] + t[6] * x[2] + t[7];
    const float cz = t[8] * x[0] + t[9] * x[1] + t[10] * x[2] + t[11];
    if (!(cz > view.near)) continue;
    const int u = exactFloorDiv(view.fx * cx + cx_half * cz, cz);
    const int v = exactFloorDiv(view.fy * cy + cy_half * cz, cz);
    if (u < 0 || v < 0 || u >= static_cast<int>(view.width) || v >= static_cast<int>(view.height))
      continue;
    const size_t pixel = static_cast<size_t>(v) * view.width + static_cast<size_t>(u);
    const float d = view.inverse_depth[pixel];
    if (d > 0.0f) {
      const float disagreement = std::abs(cz * d - 1.0f);
      const float allowed = view.occlusion_sigmas * view.inverse_depth_sigma[pixel] * cz;
      if (disagreement > allowed) continue;
    }
    float* logp = &state.log_probability[p * m];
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
    state.label[p] = best_class;
    state.confidence[p] = 1.0f / sum;
    ++observed;
  }
  return observed;
}

}  // namespace semap::gpu::reference
