#version 450
// Pass 2 of the scan: adds each tile's scanned offset (from the recursive scan of the tile
// sums) to every element of the tile. Same tile geometry as scan_tiles.comp.
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"

layout(local_size_x_id = 0) in;
layout(constant_id = 1) const uint ITEMS = 8;  // elements per thread

layout(std430, binding = 0) buffer Data { ELEM data[]; };
layout(std430, binding = 1) readonly buffer Offsets { ELEM offsets[]; };

layout(push_constant) uniform Push {
  uint count;      // elements in `data`
  uint tile_base;  // index in `offsets` of this buffer's first tile
  uint num_tiles;  // tiles in `data`
} pc;

void main() {
  const uint tile = linearWorkgroupIndex();
  if (tile >= pc.num_tiles) return;
  const ELEM add = offsets[pc.tile_base + tile];
  const uint base = tile * gl_WorkGroupSize.x * ITEMS;
  for (uint k = 0; k < ITEMS; ++k) {
    const uint i = base + k * gl_WorkGroupSize.x + gl_LocalInvocationID.x;
    if (i < pc.count) data[i] += add;
  }
}
