#version 450
// Exclusive prefix sum inside each tile of workgroup size x ITEMS elements, in place, plus
// each tile's total into `sums`, with subgroup operations (pass 1 of gpu::ScanOp where the
// device has subgroup arithmetic; scan_tiles.comp is the portable fallback).
//
// The tile is ITEMS rows of one element per thread, read and written coalesced. Each
// subgroup scans its lanes of every row (kept in registers); the per-(row, subgroup) totals,
// in sequence order, are scanned by the workgroup through shared memory; each element then
// adds its segment's offset. Three barriers per tile. Unsigned sums wrap modulo 2^32.
#extension GL_GOOGLE_include_directive : require
#extension GL_KHR_shader_subgroup_arithmetic : require
#extension GL_KHR_shader_subgroup_basic : require
#include "common.glsl"

layout(local_size_x_id = 0) in;
layout(constant_id = 1) const uint ITEMS = 8;  // elements per thread (rows per tile)

layout(std430, binding = 0) buffer Data { ELEM data[]; };
layout(std430, binding = 1) writeonly buffer Sums { ELEM sums[]; };

layout(push_constant) uniform Push {
  uint count;      // elements in `data`
  uint tile_base;  // index in `sums` of this buffer's first tile
  uint num_tiles;  // tiles in `data`
} pc;

const uint kMinSubgroupSize = 4;  // see reduce_subgroup.comp
const uint kMaxSubgroups = gl_WorkGroupSize.x / kMinSubgroupSize;
// Segment totals in sequence order: row-major over (row, subgroup).
shared ELEM segment_offsets[ITEMS * kMaxSubgroups];
shared ELEM thread_totals[kMaxSubgroups];

void main() {
  const uint tile = linearWorkgroupIndex();
  if (tile >= pc.num_tiles) return;
  const uint lid = gl_LocalInvocationID.x;
  const uint base = tile * gl_WorkGroupSize.x * ITEMS;
  const uint segments = ITEMS * gl_NumSubgroups;

  ELEM prefix[ITEMS];
  for (uint k = 0; k < ITEMS; ++k) {
    const uint i = base + k * gl_WorkGroupSize.x + lid;
    const ELEM x = i < pc.count ? data[i] : ELEM_ZERO;
    prefix[k] = subgroupExclusiveAdd(x);
    const ELEM total = subgroupAdd(x);
    if (subgroupElect()) segment_offsets[k * gl_NumSubgroups + gl_SubgroupID] = total;
  }
  barrier();

  // Exclusive scan of the segment totals: each thread takes a run of them, the runs' sums
  // are scanned across the workgroup, then each thread writes its run's offsets back.
  const uint per_thread = (segments + gl_WorkGroupSize.x - 1) / gl_WorkGroupSize.x;
  const uint first = lid * per_thread;
  ELEM run = ELEM_ZERO;
  for (uint s = first; s < min(first + per_thread, segments); ++s) run += segment_offsets[s];
  const ELEM run_prefix_in_subgroup = subgroupExclusiveAdd(run);
  const ELEM subgroup_total = subgroupAdd(run);
  if (subgroupElect()) thread_totals[gl_SubgroupID] = subgroup_total;
  barrier();
  ELEM offset = run_prefix_in_subgroup;
  for (uint g = 0; g < gl_SubgroupID; ++g) offset += thread_totals[g];
  if (lid == gl_WorkGroupSize.x - 1) sums[pc.tile_base + tile] = offset + run;
  ELEM running = offset;
  for (uint s = first; s < min(first + per_thread, segments); ++s) {
    const ELEM t = segment_offsets[s];
    segment_offsets[s] = running;
    running += t;
  }
  barrier();

  for (uint k = 0; k < ITEMS; ++k) {
    const uint i = base + k * gl_WorkGroupSize.x + lid;
    if (i < pc.count) data[i] = segment_offsets[k * gl_NumSubgroups + gl_SubgroupID] + prefix[k];
  }
}
