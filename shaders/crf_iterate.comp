#version 450
// One mean-field update of the 3-D dense CRF for every point (gpu::crf::meanField is the
// C++ reference; DESIGN.md §7): gather-only over the two kernels' CSR neighbour graphs, so
// no atomics and a deterministic result.
//   E_i(l) = log P_i(l) - w1 s1_i (sum_j k1 (1 - Q_j(l))) - w2 s2_i (sum_j k2 (mu Q_j)(l))
//   Q'_i = softmax(E_i)
// s_m,i is the per-point row scale ("after" normalisation, else 1).
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"

layout(local_size_x_id = 0) in;
layout(constant_id = 1) const uint CLASSES = 2;  // M
layout(constant_id = 2) const uint POTTS = 1;    // 1: kernel 2 uses Potts; 0: `compat`

layout(std430, binding = 0) readonly buffer LogP { float log_p[]; };  // N x M
layout(std430, binding = 1) readonly buffer Q { float q[]; };          // N x M
layout(std430, binding = 2) writeonly buffer QNext { float q_next[]; };
layout(std430, binding = 3) readonly buffer Offsets1 { uint offset1[]; };  // N + 1
layout(std430, binding = 4) readonly buffer Index1 { uint index1[]; };
layout(std430, binding = 5) readonly buffer Weight1 { float weight1[]; };
layout(std430, binding = 6) readonly buffer Offsets2 { uint offset2[]; };
layout(std430, binding = 7) readonly buffer Index2 { uint index2[]; };
layout(std430, binding = 8) readonly buffer Weight2 { float weight2[]; };
layout(std430, binding = 9) readonly buffer RowScale { vec2 row_scale[]; };  // (s1, s2) per point
layout(std430, binding = 10) readonly buffer Compat { float compat[]; };     // M x M

layout(push_constant) uniform Push {
  uint count;  // N
  float w1;
  float w2;
} pc;

void main() {
  const uint i = linearWorkgroupIndex() * gl_WorkGroupSize.x + gl_LocalInvocationID.x;
  if (i >= pc.count) return;
  float f1[CLASSES], f2[CLASSES], energy[CLASSES];
  for (uint c = 0; c < CLASSES; ++c) f1[c] = f2[c] = 0.0;
  float s1 = 0.0, s2 = 0.0;
  for (uint e = offset1[i]; e < offset1[i + 1]; ++e) {
    const float w = weight1[e];
    const uint j = index1[e] * CLASSES;
    for (uint c = 0; c < CLASSES; ++c) f1[c] += w * q[j + c];
    s1 += w;
  }
  for (uint e = offset2[i]; e < offset2[i + 1]; ++e) {
    const float w = weight2[e];
    const uint j = index2[e] * CLASSES;
    for (uint c = 0; c < CLASSES; ++c) f2[c] += w * q[j + c];
    s2 += w;
  }
  const vec2 scale = row_scale[i];
  float best = -3.0e38;
  for (uint l = 0; l < CLASSES; ++l) {
    float pairwise2 = 0.0;
    if (POTTS == 1) {
      pairwise2 = s2 - f2[l];
    } else {
      for (uint k = 0; k < CLASSES; ++k) pairwise2 += compat[l * CLASSES + k] * f2[k];
    }
    energy[l] = log_p[i * CLASSES + l] - pc.w1 * scale.x * (s1 - f1[l]) - pc.w2 * scale.y * pairwise2;
    best = max(best, energy[l]);
  }
  float sum = 0.0;
  for (uint l = 0; l < CLASSES; ++l) {
    energy[l] = exp(energy[l] - best);
    sum += energy[l];
  }
  for (uint l = 0; l < CLASSES; ++l) q_next[i * CLASSES + l] = energy[l] / sum;
}
