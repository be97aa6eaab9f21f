#version 450
// The semantic map's CRF on the device, around gpu::crf::DenseCrf::runOnDevice
// (map/gpu_semantic_map.cpp's host path is the reference), one map block per dispatch:
//   MODE 0, gather: the CRF's cloud from the block's own buffers, member k from map point
//          members[k]: world position and normal, and the fused probabilities (softmax of the
//          log-probabilities, whose largest is 0) with their logarithms, in vec4 groups;
//   MODE 1, scatter: each replaced member's CRF label (argmax of Q, first of ties) and
//          confidence into the block.
// Only these labels ever leave the device, and only when asked for.
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"

layout(local_size_x_id = 0) in;
layout(constant_id = 1) const uint MODE = 0;
layout(constant_id = 2) const uint CLASSES = 2;
const uint STRIDE = (CLASSES + 3) / 4 * 4;

layout(std430, binding = 0) readonly buffer Members { uint members[]; };  // map indices
layout(std430, binding = 1) readonly buffer WorldPositions { vec4 world_position[]; };
layout(std430, binding = 2) readonly buffer WorldNormals { vec4 world_normal[]; };
layout(std430, binding = 3) readonly buffer LogProbabilities { float log_probability[]; };
layout(std430, binding = 4) buffer CloudPositions { vec4 position[]; };
layout(std430, binding = 5) buffer CloudNormals { vec4 normal[]; };
layout(std430, binding = 6) buffer CloudProbabilities { float probability[]; };
layout(std430, binding = 7) buffer CloudLogP { float log_p[]; };
layout(std430, binding = 8) readonly buffer Q { float q[]; };  // members x STRIDE
layout(std430, binding = 9) buffer CrfLabels { uint crf_label[]; };
layout(std430, binding = 10) buffer CrfConfidences { float crf_confidence[]; };
layout(std430, binding = 11) readonly buffer Replace { uint replace[]; };  // per member

layout(push_constant) uniform Push {
  uint count;         // members in all; those of other blocks are left to their dispatches
  uint block_first;   // the block's first map index
  uint block_count;   // its points
} pc;

void gather(uint k, uint i) {
  position[k] = vec4(world_position[i].xyz, 1.0);
  normal[k] = vec4(world_normal[i].xyz, 0.0);
  float sum = 0.0;
  for (uint c = 0; c < CLASSES; ++c) sum += exp(log_probability[i * CLASSES + c]);
  for (uint c = 0; c < STRIDE; ++c) {
    const float p = c < CLASSES ? exp(log_probability[i * CLASSES + c]) / sum : 0.0;
    probability[k * STRIDE + c] = p;
    log_p[k * STRIDE + c] = c < CLASSES ? log(max(p, 1e-30)) : -1e30;
  }
}

void scatter(uint k, uint i) {
  if (replace[k] == 0) return;
  uint best = 0;
  for (uint c = 1; c < CLASSES; ++c)
    if (q[k * STRIDE + c] > q[k * STRIDE + best]) best = c;
  crf_label[i] = best;
  crf_confidence[i] = q[k * STRIDE + best];
}

void main() {
  const uint k = linearWorkgroupIndex() * gl_WorkGroupSize.x + gl_LocalInvocationID.x;
  if (k >= pc.count || members[k] < pc.block_first || members[k] - pc.block_first >= pc.block_count)
    return;
  const uint i = members[k] - pc.block_first;
  if (MODE == 0) gather(k, i); else scatter(k, i);
}
