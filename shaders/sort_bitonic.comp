#version 450
// Bitonic sort of 16-byte records (uvec4: key high word, key low word, value, unused) by
// (x, y, z), ascending, over a power-of-two array (gpu/ops/sort.h). Records are unique in
// (x, y, z) when the value is an index, so the order is the stable one.
//   MODE 0: one global compare-exchange step (k, j): thread t owns the pair i, i + j.
//   MODE 1: every stage k <= TILE within each tile of TILE = 2 x workgroup records, in
//           shared memory: the first log2(TILE) stages in one dispatch.
//   MODE 2: the steps j < TILE of one stage k > TILE, in shared memory.
// A pair sorts ascending where (i & k) == 0 (i its lower index), so that after stage k every
// run of k records is sorted and runs alternate in direction until the last stage.
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"

layout(local_size_x_id = 0) in;
layout(constant_id = 1) const uint MODE = 0;

layout(std430, binding = 0) buffer Records { uvec4 record[]; };

layout(push_constant) uniform Push {
  uint k;      // the stage: runs of k records come out sorted
  uint j;      // MODE 0: the step's distance
  uint pairs;  // half the array's length
} pc;

const uint TILE = 2 * gl_WorkGroupSize.x;
shared uvec4 tile[TILE];

bool greater(uvec4 a, uvec4 b) {
  if (a.x != b.x) return a.x > b.x;
  if (a.y != b.y) return a.y > b.y;
  return a.z > b.z;
}

// Orders the pair (i, i + j) of the tile; `first` is the tile's first global index.
void exchangeShared(uint first, uint k, uint j, uint t) {
  const uint i = (t / j) * 2 * j + t % j;
  const bool ascending = ((first + i) & k) == 0;
  const uvec4 a = tile[i], b = tile[i + j];
  if (greater(a, b) == ascending) {
    tile[i] = b;
    tile[i + j] = a;
  }
}

void main() {
  const uint group = linearWorkgroupIndex();
  const uint t = gl_LocalInvocationID.x;
  if (MODE == 0) {
    const uint p = group * gl_WorkGroupSize.x + t;
    if (p >= pc.pairs) return;
    const uint i = (p / pc.j) * 2 * pc.j + p % pc.j;
    const bool ascending = (i & pc.k) == 0;
    const uvec4 a = record[i], b = record[i + pc.j];
    if (greater(a, b) == ascending) {
      record[i] = b;
      record[i + pc.j] = a;
    }
    return;
  }
  if (group * gl_WorkGroupSize.x >= pc.pairs) return;  // a whole padding group
  const uint first = group * TILE;
  tile[t] = record[first + t];
  tile[t + gl_WorkGroupSize.x] = record[first + t + gl_WorkGroupSize.x];
  barrier();
  if (MODE == 1) {
    for (uint k = 2; k <= TILE; k *= 2)
      for (uint j = k / 2; j > 0; j /= 2) {
        exchangeShared(first, k, j, t);
        barrier();
      }
  } else {
    for (uint j = TILE / 2; j > 0; j /= 2) {
      exchangeShared(first, pc.k, j, t);
      barrier();
    }
  }
  record[first + t] = tile[t];
  record[first + t + gl_WorkGroupSize.x] = tile[t + gl_WorkGroupSize.x];
}
