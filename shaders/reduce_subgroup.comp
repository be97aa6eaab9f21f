#version 450
// Reduces each tile of workgroup size x ITEMS elements to one value (sum, min or max) with
// subgroup operations: each thread folds ITEMS coalesced elements, subgroups reduce their
// lanes, and the first subgroup reduces the subgroup results (one barrier). Used where the
// device has subgroup arithmetic in compute; reduce_tiles.comp is the portable fallback.
#extension GL_GOOGLE_include_directive : require
#extension GL_KHR_shader_subgroup_arithmetic : require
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

// One slot per subgroup; subgroups have at least kMinSubgroupSize lanes on every device
// semap supports, so this covers any subgroup size the driver picks.
const uint kMinSubgroupSize = 4;
shared ELEM subgroup_values[gl_WorkGroupSize.x / kMinSubgroupSize];

ELEM identity() {
  return OP == 1 ? ELEM_MIN_IDENTITY : (OP == 2 ? ELEM_MAX_IDENTITY : ELEM_ZERO);
}

ELEM combine(ELEM a, ELEM b) {
  return OP == 1 ? min(a, b) : (OP == 2 ? max(a, b) : a + b);
}

ELEM subgroupCombine(ELEM v) {
  return OP == 1 ? subgroupMin(v) : (OP == 2 ? subgroupMax(v) : subgroupAdd(v));
}

void main() {
  const uint tile = linearWorkgroupIndex();
  if (tile >= pc.num_tiles) return;
  const uint base = tile * gl_WorkGroupSize.x * ITEMS;

  ELEM acc = identity();
  for (uint k = 0; k < ITEMS; ++k) {
    const uint i = base + k * gl_WorkGroupSize.x + gl_LocalInvocationID.x;
    if (i < pc.count) acc = combine(acc, data[i]);
  }
  acc = subgroupCombine(acc);
  if (subgroupElect()) subgroup_values[gl_SubgroupID] = acc;
  barrier();
  if (gl_SubgroupID == 0) {
    ELEM v = identity();
    for (uint s = gl_SubgroupInvocationID; s < gl_NumSubgroups; s += gl_SubgroupSize)
      v = combine(v, subgroup_values[s]);
    v = subgroupCombine(v);
    if (subgroupElect()) partials[pc.tile_base + tile] = v;
  }
}
