#include "gpu/reference.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "gpu/ops/fusion_point.h"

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

size_t fuseLabels(FusionState& state, const FusionView& view, size_t first) {
  const size_t points = state.keyframe.size();
  const uint32_t m = view.classes;
  const auto keyframes = static_cast<uint32_t>(view.transforms.size() / 12);
  const fusion::ObserverView observer{view.inverse_depth.data(),
                                      view.inverse_depth_sigma.data(),
                                      view.scores.data(),
                                      view.log_table.data(),
                                      view.width,
                                      view.height,
                                      m,
                                      view.fx,
                                      view.fy,
                                      view.cx,
                                      view.cy,
                                      view.near,
                                      view.occlusion_sigmas};
  size_t observed = 0;
  for (size_t p = first; p < points; ++p) {
    const uint32_t kf = state.keyframe[p];
    if (kf >= keyframes) continue;
    observed +=
        fusion::fusePoint(&state.position[4 * p], &view.transforms[12 * kf], observer,
                          &state.log_probability[p * m], state.label[p], state.confidence[p]);
  }
  return observed;
}

}  // namespace semap::gpu::reference
