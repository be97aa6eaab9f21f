#version 450
// Reduces each tile of workgroup size x ITEMS elements to one value (sum, min or max) written
// to `partials`; gpu::ReduceOp repeats it on the partials until one value is left. The
// workgroup size must be a power of two (tree reduction in shared memory).
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"

layout(local_size_x_id = 0) in;
layout(constant_id = 1) const uint ITEMS = 8;  // elements per thread
layout(constant_id = 2) const uint OP = 0;     // 0 sum, 1 min, 2 max (gpu::ReduceOp::Kind)

layout(std430, binding = 0) readonly buffer Data { ELEM data[]; };
layout(std430, binding = 1) writeonly buffer Partials { ELEM partials[]; };

layout(push_constant) uniform Push {
  uint count;      // elements in `data`
  uint tile_base;  // index in `partials` of this buffer's first tile
  uint num_tiles;  // tiles in `data`
} pc;

shared ELEM thread_values[gl_WorkGroupSize.x];

ELEM identity() {
  return OP == 1 ? ELEM_MIN_IDENTITY : (OP == 2 ? ELEM_MAX_IDENTITY : ELEM_ZERO);
}

ELEM combine(ELEM a, ELEM b) {
  return OP == 1 ? min(a, b) : (OP == 2 ? max(a, b) : a + b);
}

void main() {
  const uint tile = linearWorkgroupIndex();
  if (tile >= pc.num_tiles) return;
  const uint lid = gl_LocalInvocationID.x;
  const uint base = tile * gl_WorkGroupSize.x * ITEMS;

  ELEM acc = identity();
  for (uint k = 0; k < ITEMS; ++k) {
    const uint i = base + k * gl_WorkGroupSize.x + lid;
    if (i < pc.count) acc = combine(acc, data[i]);
  }
  thread_values[lid] = acc;
  barrier();
  for (uint stride = gl_WorkGroupSize.x / 2; stride > 0; stride >>= 1) {
    if (lid < stride) thread_values[lid] = combine(thread_values[lid], thread_values[lid + stride]);
    barrier();
  }
  if (lid == 0) partials[pc.tile_base + tile] = thread_values[0];
}
