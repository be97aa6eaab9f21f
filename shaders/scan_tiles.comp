#version 450
// Exclusive prefix sum inside each tile of TILE = workgroup size x ITEMS elements, in place,
// plus each tile's total into `sums` (pass 1 of the scan; gpu::ScanOp runs it recursively on
// the sums and then adds them back with scan_add.comp).
//
// Each thread loads ITEMS elements coalesced into shared memory, scans its own run of ITEMS
// consecutive elements sequentially, the workgroup scans the per-thread totals
// (Hillis-Steele in shared memory, so no subgroup size is assumed), and the results are
// stored coalesced. Unsigned sums wrap modulo 2^32, exactly as the C++ reference does.
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"

layout(local_size_x_id = 0) in;
layout(constant_id = 1) const uint ITEMS = 8;  // elements per thread

layout(std430, binding = 0) buffer Data { ELEM data[]; };
layout(std430, binding = 1) writeonly buffer Sums { ELEM sums[]; };

layout(push_constant) uniform Push {
  uint count;      // elements in `data`
  uint tile_base;  // index in `sums` of this buffer's first tile
  uint num_tiles;  // tiles in `data` (= ceil(count / TILE))
} pc;

const uint TILE = gl_WorkGroupSize.x * ITEMS;
// One padding slot every 32 elements spreads a thread's run of ITEMS over shared memory
// banks; without it the sequential pass is an ITEMS-way bank conflict on most GPUs.
#define PAD(i) ((i) + ((i) >> 5))
shared ELEM tile_values[TILE + TILE / 32];
shared ELEM thread_totals[gl_WorkGroupSize.x];

void main() {
  const uint tile = linearWorkgroupIndex();
  if (tile >= pc.num_tiles) return;
  const uint lid = gl_LocalInvocationID.x;
  const uint base = tile * TILE;

  for (uint k = 0; k < ITEMS; ++k) {
    const uint i = k * gl_WorkGroupSize.x + lid;
    tile_values[PAD(i)] = base + i < pc.count ? data[base + i] : ELEM_ZERO;
  }
  barrier();

  ELEM run = ELEM_ZERO;
  for (uint k = 0; k < ITEMS; ++k) {
    const uint i = PAD(lid * ITEMS + k);
    const ELEM v = tile_values[i];
    tile_values[i] = run;
    run += v;
  }
  thread_totals[lid] = run;
  barrier();

  for (uint offset = 1; offset < gl_WorkGroupSize.x; offset <<= 1) {
    const ELEM add = lid >= offset ? thread_totals[lid - offset] : ELEM_ZERO;
    barrier();
    thread_totals[lid] += add;
    barrier();
  }

  const ELEM prefix = lid > 0 ? thread_totals[lid - 1] : ELEM_ZERO;
  for (uint k = 0; k < ITEMS; ++k) tile_values[PAD(lid * ITEMS + k)] += prefix;
  if (lid == gl_WorkGroupSize.x - 1) sums[pc.tile_base + tile] = thread_totals[lid];
  barrier();

  for (uint k = 0; k < ITEMS; ++k) {
    const uint i = k * gl_WorkGroupSize.x + lid;
    if (base + i < pc.count) data[base + i] = tile_values[PAD(i)];
  }
}
