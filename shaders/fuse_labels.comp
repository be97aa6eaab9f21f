#version 450
// Recursive Bayesian label fusion (paper eq. 3; docs/architecture.md §6), in three passes (MODE):
//   0 select: every point of a run (points of one keyframe, gpu/ops/fusion.h) is moved into
//     the observing keyframe's camera and projected; unless it falls outside the image,
//     behind the camera, or is occluded according to the keyframe's inverse depth, it is
//     appended with its pixel to the list of observed points;
//   2 grid: the update's workgroup counts from the list's length (one workgroup);
//   1 update: every listed point's log-probabilities gain log(max(score, eps)) of its
//     pixel, then are normalised so that the largest is 0. Label = the first class with the
//     largest log-probability; confidence = its probability.
// Two passes rather than one because lavapipe runs 8 points in the lanes of a vector and
// executes every instruction for all of them: a rejected point would pay for the update.
// The list's order varies from run to run; each point's update does not depend on it.
//
// Bit-identical to gpu::reference::fuseLabels: only correctly rounded operations (add, sub,
// mul, compare) decide the state, every expression is `precise` (no fused multiply-add),
// logarithms come from a table of the 256 score values made on the host, and the pixel is
// found by exact comparisons rather than a division. Only the confidence uses exp and a
// division (it is derived, not state).
#extension GL_GOOGLE_include_directive : require
#if defined(SEMAP_SUBGROUP_APPEND)
#extension GL_KHR_shader_subgroup_ballot : require
#endif
#include "common.glsl"

layout(local_size_x_id = 0) in;
// M as a specialisation constant: the per-class loops unroll and the point's state lives in
// registers, read once and written once.
layout(constant_id = 1) const uint CLASSES = 2;
layout(constant_id = 2) const uint MODE = 0;  // 0 select, 1 update, 2 grid

layout(std430, binding = 0) readonly buffer Positions { vec4 position_in_keyframe[]; };
layout(std430, binding = 1) buffer LogProbabilities { float log_probability[]; };  // point-major
layout(std430, binding = 2) writeonly buffer Labels { uint label[]; };
layout(std430, binding = 3) writeonly buffer Confidences { float confidence[]; };
layout(std430, binding = 4) readonly buffer InverseDepth { float inverse_depth[]; };
layout(std430, binding = 5) readonly buffer InverseDepthSigma { float inverse_depth_sigma[]; };
layout(std430, binding = 6) readonly buffer Scores { uint score_words[]; };  // uint8, H x W x M
layout(std430, binding = 7) readonly buffer LogTable { float log_of_score[]; };  // 256 entries
// The observed points: their count, the update's workgroup counts (x, y, z), then
// (point, pixel) pairs.
layout(std430, binding = 8) buffer Observed {
  uint observed_count;
  uint update_groups[3];
  uvec2 observed[];
};

layout(push_constant) uniform Push {
  vec4 r0, r1, r2;   // select: the run's observer_from_keyframe, a 3x4 row-major matrix (Sim3)
  uint first;        // select: the run, points [first, end) of the block
  uint end;
  uint width;        // of the observing keyframe, pixels
  uint height;
  float fx, fy;      // its intrinsics
  float cx_half;     // cx + 0.5: pixel i covers [i - 0.5, i + 0.5)
  float cy_half;
  float near;        // points closer than this (along z) are behind the camera
  float occlusion_sigmas;  // allowed |z * d - 1| in units of z * sigma(d)
  uint max_groups_x;       // grid: the device's maxComputeWorkGroupCount[0]
} pc;

// The integer i with i * z <= numerator < (i + 1) * z in rounded arithmetic: floor(n / z)
// found without trusting the division (its precision is implementation-defined).
int exactFloorDiv(float numerator, float z) {
  int i = int(floor(numerator / z));
  for (int step = 0; step < 4 && float(i) * z > numerator; ++step) --i;
  for (int step = 0; step < 4 && float(i + 1) * z <= numerator; ++step) ++i;
  return i;
}

// Point p's pixel in the observer, or -1 where fusion rejects it.
int observedPixel(uint p) {
  const vec4 x = position_in_keyframe[p];
  precise float cx = pc.r0.x * x.x + pc.r0.y * x.y + pc.r0.z * x.z + pc.r0.w;
  precise float cy = pc.r1.x * x.x + pc.r1.y * x.y + pc.r1.z * x.z + pc.r1.w;
  precise float cz = pc.r2.x * x.x + pc.r2.y * x.y + pc.r2.z * x.z + pc.r2.w;
  if (!(cz > pc.near)) return -1;
  precise float u_numerator = pc.fx * cx + pc.cx_half * cz;
  precise float v_numerator = pc.fy * cy + pc.cy_half * cz;
  const int u = exactFloorDiv(u_numerator, cz);
  const int v = exactFloorDiv(v_numerator, cz);
  if (u < 0 || v < 0 || u >= int(pc.width) || v >= int(pc.height)) return -1;
  const uint pixel = uint(v) * pc.width + uint(u);
  // Occlusion: where the keyframe has an inverse depth d, the point must agree with it.
  const float d = inverse_depth[pixel];
  if (d > 0.0) {
    precise float disagreement = abs(cz * d - 1.0);
    precise float allowed = pc.occlusion_sigmas * inverse_depth_sigma[pixel] * cz;
    if (disagreement > allowed) return -1;
  }
  return int(pixel);
}

#if defined(SEMAP_SUBGROUP_APPEND)
// A subgroup's observed points are appended together: one atomic on the list per subgroup,
// the slots within it from a ballot (no barrier; on lavapipe a subgroup is one vector).
void select() {
  const uint p = pc.first + linearWorkgroupIndex() * gl_WorkGroupSize.x + gl_LocalInvocationID.x;
  const int pixel = p < pc.end ? observedPixel(p) : -1;
  const uvec4 ballot = subgroupBallot(pixel >= 0);
  const uint count = subgroupBallotBitCount(ballot);
  uint base = 0;
  if (subgroupElect() && count > 0) base = atomicAdd(observed_count, count);
  base = subgroupBroadcastFirst(base);
  if (pixel >= 0) observed[base + subgroupBallotExclusiveBitCount(ballot)] = uvec2(p, uint(pixel));
}
#else
// Without subgroup ballots, per workgroup: one atomic on the list, the slots within it from
// shared memory.
shared uint group_observed, group_base;

void select() {
  const uint p = pc.first + linearWorkgroupIndex() * gl_WorkGroupSize.x + gl_LocalInvocationID.x;
  const int pixel = p < pc.end ? observedPixel(p) : -1;
  if (gl_LocalInvocationIndex == 0) group_observed = 0;
  barrier();
  uint slot = 0;
  if (pixel >= 0) slot = atomicAdd(group_observed, 1u);
  barrier();
  if (gl_LocalInvocationIndex == 0) group_base = atomicAdd(observed_count, group_observed);
  barrier();
  if (pixel >= 0) observed[group_base + slot] = uvec2(p, uint(pixel));
}
#endif

// As Grid::linear: x within the device's limit, y the rows of it.
void grid() {
  if (gl_LocalInvocationIndex != 0) return;
  const uint groups = (observed_count + gl_WorkGroupSize.x - 1) / gl_WorkGroupSize.x;
  const uint x = min(groups, pc.max_groups_x);
  update_groups[0] = x;
  update_groups[1] = x == 0 ? 1 : (groups + x - 1) / x;
  update_groups[2] = 1;
}

// The words holding a pixel's M bytes, loaded once.
const uint SCORE_WORDS = (CLASSES + 3) / 4 + 1;

void update() {
  const uint k = linearWorkgroupIndex() * gl_WorkGroupSize.x + gl_LocalInvocationID.x;
  if (k >= observed_count) return;
  const uint p = observed[k].x, pixel = observed[k].y;
  const uint base = p * CLASSES;
  const uint scores = pixel * CLASSES;
  const uint first_word = scores >> 2;
  uint words[SCORE_WORDS];
  for (uint w = 0; w < SCORE_WORDS; ++w)
    words[w] = first_word + w <= ((scores + CLASSES - 1) >> 2) ? score_words[first_word + w] : 0u;
  float l[CLASSES];
  precise float best = -3.0e38;
  for (uint c = 0; c < CLASSES; ++c) {
    const uint at = (scores & 3u) + c;  // byte within `words`
    const uint score = (words[at >> 2] >> (8u * (at & 3u))) & 255u;
    precise float v = log_probability[base + c] + log_of_score[score];
    l[c] = v;
    best = max(best, v);
  }
  uint best_class = 0;
  float sum = 0.0;
  bool found = false;
  for (uint c = 0; c < CLASSES; ++c) {
    precise float v = l[c] - best;
    log_probability[base + c] = v;
    if (!found && v == 0.0) {
      best_class = c;
      found = true;
    }
    sum += exp(v);
  }
  label[p] = best_class;
  confidence[p] = 1.0 / sum;
}

void main() {
  if (MODE == 0) select();
  if (MODE == 1) update();
  if (MODE == 2) grid();
}
