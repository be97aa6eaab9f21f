// C++ references for the GPU kernels in gpu/ops: the answers the tests compare against.
// Integer results must match the GPU exactly; float results within a stated tolerance,
// since the GPU adds in a different order.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "gpu/ops/fusion.h"
#include "gpu/ops/reduce.h"

namespace semap::gpu::reference {

// In-place exclusive prefix sum; returns the total. uint32 wraps modulo 2^32.
uint32_t exclusiveScan(std::span<uint32_t> values);
// Float version, accumulated in double (the accurate answer, not the GPU's rounding).
double exclusiveScan(std::span<float> values);

uint32_t reduce(std::span<const uint32_t> values, ReduceOp::Kind kind);
// Sums accumulate in double; min/max are exact.
double reduce(std::span<const float> values, ReduceOp::Kind kind);

// Label fusion exactly as shaders/fuse_labels.comp computes it (see there): the same
// operations in the same order, so log-probabilities and labels are bit-identical;
// confidences agree to float rounding of exp. Vectors are the host copies of the buffers in
// FusionPoints / FusionObservation; `scores` is unpadded (H x W x M bytes).
struct FusionView {
  std::vector<float> transforms;  // 12 per keyframe
  std::vector<float> inverse_depth, inverse_depth_sigma;
  std::vector<uint8_t> scores;
  std::vector<float> log_table;
  uint32_t width = 0, height = 0, classes = 0;
  float fx = 0, fy = 0, cx = 0, cy = 0, near = kFusionNear, occlusion_sigmas = kOcclusionSigmas;
};
struct FusionState {
  std::vector<uint32_t> keyframe;
  std::vector<float> position;         // 4 per point
  std::vector<float> log_probability;  // classes per point
  std::vector<uint32_t> label;
  std::vector<float> confidence;
};
// Fuses into points [first, end); returns how many the view observed (and so updated).
size_t fuseLabels(FusionState& state, const FusionView& view, size_t first = 0);

}  // namespace semap::gpu::reference
