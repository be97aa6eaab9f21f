#version 450
// Recursive Bayesian label fusion (paper eq. 3; DESIGN.md §6): every map point is moved into
// the observing keyframe's camera, projected, and — unless it falls outside the image,
// behind the camera, or is occluded according to the keyframe's inverse depth — its
// log-probabilities gain log(max(score, eps)) of the pixel it lands on, then are normalised
// so that the largest is 0. Label = the first class with the largest log-probability;
// confidence = its probability.
//
// Bit-identical to gpu::reference::fuseLabels: only correctly rounded operations (add, sub,
// mul, compare) decide the state, every expression is `precise` (no fused multiply-add),
// logarithms come from a table of the 256 score values made on the host, and the pixel is
// found by exact comparisons rather than a division. Only the confidence uses exp and a
// division (it is derived, not state).
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"

layout(local_size_x_id = 0) in;
// M as a specialisation constant: the per-class loops unroll and the point's state lives in
// registers, read once and written once.
layout(constant_id = 1) const uint CLASSES = 2;

layout(std430, binding = 0) readonly buffer Keyframes { uint keyframe_of_point[]; };
layout(std430, binding = 1) readonly buffer Positions { vec4 position_in_keyframe[]; };
layout(std430, binding = 2) buffer LogProbabilities { float log_probability[]; };  // point-major
layout(std430, binding = 3) writeonly buffer Labels { uint label[]; };
layout(std430, binding = 4) writeonly buffer Confidences { float confidence[]; };
// observer_from_keyframe for every keyframe: 12 floats, a 3x4 row-major matrix (Sim3).
layout(std430, binding = 5) readonly buffer Transforms { vec4 transform[]; };
layout(std430, binding = 6) readonly buffer InverseDepth { float inverse_depth[]; };
layout(std430, binding = 7) readonly buffer InverseDepthSigma { float inverse_depth_sigma[]; };
layout(std430, binding = 8) readonly buffer Scores { uint score_words[]; };  // uint8, H x W x M
layout(std430, binding = 9) readonly buffer LogTable { float log_of_score[]; };  // 256 entries

layout(push_constant) uniform Push {
  uint first;        // the first point of this block to fuse (those before it are left alone)
  uint count;        // points in this block
  uint classes;      // M, as CLASSES (checked on the host)
  uint width;        // of the observing keyframe, pixels
  uint height;
  float fx, fy;      // its intrinsics
  float cx_half;     // cx + 0.5: pixel i covers [i - 0.5, i + 0.5)
  float cy_half;
  float near;        // points closer than this (along z) are behind the camera
  float occlusion_sigmas;  // allowed |z * d - 1| in units of z * sigma(d)
  uint keyframes;    // entries in `transform`
} pc;

// The integer i with i * z <= numerator < (i + 1) * z in rounded arithmetic: floor(n / z)
// found without trusting the division (its precision is implementation-defined).
int exactFloorDiv(float numerator, float z) {
  int i = int(floor(numerator / z));
  for (int step = 0; step < 4 && float(i) * z > numerator; ++step) --i;
  for (int step = 0; step < 4 && float(i + 1) * z <= numerator; ++step) ++i;
  return i;
}

// The words holding a pixel's M bytes, loaded once.
const uint SCORE_WORDS = (CLASSES + 3) / 4 + 1;

void main() {
  const uint p = pc.first + linearWorkgroupIndex() * gl_WorkGroupSize.x + gl_LocalInvocationID.x;
  if (p >= pc.count) return;
  const uint kf = keyframe_of_point[p];
  if (kf >= pc.keyframes) return;
  const vec4 x = position_in_keyframe[p];
  // Three vector loads rather than twelve scalar ones (lavapipe pays per load).
  const vec4 r0 = transform[kf * 3u], r1 = transform[kf * 3u + 1u], r2 = transform[kf * 3u + 2u];
  precise float cx = r0.x * x.x + r0.y * x.y + r0.z * x.z + r0.w;
  precise float cy = r1.x * x.x + r1.y * x.y + r1.z * x.z + r1.w;
  precise float cz = r2.x * x.x + r2.y * x.y + r2.z * x.z + r2.w;
  if (!(cz > pc.near)) return;
  precise float u_numerator = pc.fx * cx + pc.cx_half * cz;
  precise float v_numerator = pc.fy * cy + pc.cy_half * cz;
  const int u = exactFloorDiv(u_numerator, cz);
  const int v = exactFloorDiv(v_numerator, cz);
  if (u < 0 || v < 0 || u >= int(pc.width) || v >= int(pc.height)) return;
  const uint pixel = uint(v) * pc.width + uint(u);

  // Occlusion: where the keyframe has an inverse depth d, the point must agree with it.
  const float d = inverse_depth[pixel];
  if (d > 0.0) {
    precise float disagreement = abs(cz * d - 1.0);
    precise float allowed = pc.occlusion_sigmas * inverse_depth_sigma[pixel] * cz;
    if (disagreement > allowed) return;
  }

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
