#version 450
// One mean-field update of the 3-D dense CRF for every point (gpu::crf::meanField is the
// C++ reference; docs/architecture.md §7): gather-only over the two kernels' CSR neighbour graphs, so
// no atomics and a deterministic result.
//   E_i(l) = log P_i(l) - w1 s1_i (sum_j k1 (1 - Q_j(l))) - w2 s2_i (sum_j k2 (mu Q_j)(l))
//   Q'_i = softmax(E_i)
// s_m,i is the per-point row scale ("after" normalisation, else 1).
//
// Per-point rows are vec4 groups of classes (GROUPS per point, padded with Q = 0 and
// log P = -1e30, which stay 0 and never win): a neighbour's Q is read with GROUPS vector
// loads rather than M scalar ones, and the accumulators are a handful of registers. On
// lavapipe this is what the iterations' time is made of.
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"

layout(local_size_x_id = 0) in;
layout(constant_id = 1) const uint CLASSES = 2;  // M
layout(constant_id = 2) const uint POTTS = 1;    // 1: kernel 2 uses Potts; 0: `compat`
// Row layout of each kernel's graph slice (gpu/crf/device_graph.h): 0 = compact rows
// [rows[r], rows[r + 1]); K = slotted, row r the first rows[r] of the K slots at r * K.
layout(constant_id = 3) const uint STRIDE1 = 0;
layout(constant_id = 4) const uint STRIDE2 = 0;
const uint GROUPS = (CLASSES + 3) / 4;

layout(std430, binding = 0) readonly buffer LogP { vec4 log_p[]; };  // N x GROUPS
layout(std430, binding = 1) readonly buffer Q { vec4 q[]; };          // N x GROUPS
layout(std430, binding = 2) writeonly buffer QNext { vec4 q_next[]; };
layout(std430, binding = 3) readonly buffer Rows1 { uint rows1[]; };  // slice points + 1
layout(std430, binding = 4) readonly buffer Index1 { uint index1[]; };
layout(std430, binding = 5) readonly buffer Weight1 { float weight1[]; };
layout(std430, binding = 6) readonly buffer RowScale1 { float row_scale1[]; };
layout(std430, binding = 7) readonly buffer Rows2 { uint rows2[]; };
layout(std430, binding = 8) readonly buffer Index2 { uint index2[]; };
layout(std430, binding = 9) readonly buffer Weight2 { float weight2[]; };
layout(std430, binding = 10) readonly buffer RowScale2 { float row_scale2[]; };
layout(std430, binding = 11) readonly buffer Compat { vec4 compat[]; };  // M x GROUPS

layout(push_constant) uniform Push {
  uint first;  // the graph slice's first point (gpu/crf/device_graph.h)
  uint count;  // its points
  float w1;
  float w2;
} pc;

void main() {
  const uint r = linearWorkgroupIndex() * gl_WorkGroupSize.x + gl_LocalInvocationID.x;
  if (r >= pc.count) return;
  const uint i = pc.first + r;  // the point; r is its row in the slice
  vec4 f1[GROUPS], f2[GROUPS];
  for (uint g = 0; g < GROUPS; ++g) f1[g] = f2[g] = vec4(0.0);
  float s1 = 0.0, s2 = 0.0;
  const uint begin1 = STRIDE1 > 0 ? r * STRIDE1 : rows1[r];
  const uint end1 = STRIDE1 > 0 ? begin1 + rows1[r] : rows1[r + 1];
  for (uint e = begin1; e < end1; ++e) {
    const float w = weight1[e];
    const uint j = index1[e] * GROUPS;
    for (uint g = 0; g < GROUPS; ++g) f1[g] += w * q[j + g];
    s1 += w;
  }
  const uint begin2 = STRIDE2 > 0 ? r * STRIDE2 : rows2[r];
  const uint end2 = STRIDE2 > 0 ? begin2 + rows2[r] : rows2[r + 1];
  for (uint e = begin2; e < end2; ++e) {
    const float w = weight2[e];
    const uint j = index2[e] * GROUPS;
    for (uint g = 0; g < GROUPS; ++g) f2[g] += w * q[j + g];
    s2 += w;
  }
  const float a1 = pc.w1 * row_scale1[i], a2 = pc.w2 * row_scale2[i];
  vec4 energy[GROUPS];
  vec4 best4 = vec4(-3.0e38);
  for (uint g = 0; g < GROUPS; ++g) {
    vec4 pairwise2;
    if (POTTS == 1) {
      pairwise2 = s2 - f2[g];
    } else {
      for (uint c = 0; c < 4; ++c) {
        const uint l = min(4 * g + c, CLASSES - 1);  // padding lanes: any row, never wins
        float sum = 0.0;
        for (uint k = 0; k < GROUPS; ++k) sum += dot(compat[l * GROUPS + k], f2[k]);
        pairwise2[c] = sum;
      }
    }
    energy[g] = log_p[i * GROUPS + g] - a1 * (s1 - f1[g]) - a2 * pairwise2;
    best4 = max(best4, energy[g]);
  }
  const float best = max(max(best4.x, best4.y), max(best4.z, best4.w));
  float sum = 0.0;
  for (uint g = 0; g < GROUPS; ++g) {
    energy[g] = exp(energy[g] - best);
    sum += energy[g].x + energy[g].y + energy[g].z + energy[g].w;
  }
  const float inverse = 1.0 / sum;
  for (uint g = 0; g < GROUPS; ++g) q_next[i * GROUPS + g] = energy[g] * inverse;
}
