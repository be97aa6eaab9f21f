#version 450
// The CRF's neighbour graph, one point per thread, in two passes over the same candidates
// (gpu::crf::buildNeighborGraph is the reference and finds exactly the same ones):
//   MODE 0: count the points j != i within `radius` in the 27 cells around i's cell;
//   MODE 1: write the kept neighbours at offset[i] (from a scan of the kept counts): all of
//           them, or — when there are more than `keep` — candidate floor((t + 1/2) * count /
//           keep) for t = 0 .. keep - 1 (stratified), its kernel value scaled by count / keep.
// Cells are found in a host-built hash table (linear probing) of the cell grid; candidates
// are visited in a fixed order (cells x, y, z outermost to innermost, points by index), so
// the result does not depend on scheduling. Distances are `precise` float, as in the
// reference.
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"

layout(local_size_x_id = 0) in;
layout(constant_id = 1) const uint MODE = 0;      // 0 count, 1 fill
layout(constant_id = 2) const uint FEATURES = 3;  // length of the kernel's feature vector

layout(std430, binding = 0) readonly buffer Positions { vec4 position[]; };
layout(std430, binding = 1) readonly buffer Cells { ivec4 cell_of[]; };
layout(std430, binding = 2) readonly buffer Order { uint order[]; };
// Hash table entries: (key high word, key low word, begin, end); key high 0xffffffff = empty.
layout(std430, binding = 3) readonly buffer Table { uvec4 table[]; };
layout(std430, binding = 4) readonly buffer Features { float feature[]; };  // N x FEATURES
layout(std430, binding = 5) buffer Counts { uint candidates[]; };          // MODE 0 writes
layout(std430, binding = 6) readonly buffer Offsets { uint offset[]; };    // MODE 1 reads
layout(std430, binding = 7) writeonly buffer Index { uint neighbor[]; };
layout(std430, binding = 8) writeonly buffer Weight { float weight[]; };

layout(push_constant) uniform Push {
  uint count;        // points
  uint table_mask;   // table size - 1 (a power of two)
  uint keep;         // max_neighbors; 0 = all
  float radius2;     // squared radius, map units
  float inv_2_theta_p2;  // 1 / (2 theta_p^2)
  float inv_2_theta_g2;  // 1 / (2 theta_g^2)
} pc;

// Must match CellGrid::key and the host's table hash (gpu/crf/crf_graph_gpu.cpp).
uvec2 cellKey(ivec3 c) {
  const uint x = uint(c.x + (1 << 20)), y = uint(c.y + (1 << 20)), z = uint(c.z + (1 << 20));
  // (x << 42) | (y << 21) | z as two 32-bit words.
  const uint high = (x << 10) | (y >> 11);
  const uint low = (y << 21) | z;
  return uvec2(high, low);
}

uint tableSlot(uvec2 key) { return (key.y * 0x9E3779B1u ^ key.x * 0x85EBCA77u) & pc.table_mask; }

// [begin, end) of the cell's run in `order`, or an empty range.
uvec2 findCell(ivec3 c) {
  const uvec2 key = cellKey(c);
  uint slot = tableSlot(key);
  for (uint probe = 0; probe <= pc.table_mask; ++probe) {
    const uvec4 e = table[slot];
    if (e.x == 0xffffffffu) return uvec2(0, 0);
    if (e.x == key.x && e.y == key.y) return e.zw;
    slot = (slot + 1) & pc.table_mask;
  }
  return uvec2(0, 0);
}

float kernelValue(uint i, uint j) {
  precise vec3 d = position[i].xyz - position[j].xyz;
  precise float dp = d.x * d.x + d.y * d.y + d.z * d.z;
  precise float dg = 0.0;
  for (uint f = 0; f < FEATURES; ++f) {
    precise float e = feature[i * FEATURES + f] - feature[j * FEATURES + f];
    dg += e * e;
  }
  return exp(-dp * pc.inv_2_theta_p2 - dg * pc.inv_2_theta_g2);
}

void main() {
  const uint i = linearWorkgroupIndex() * gl_WorkGroupSize.x + gl_LocalInvocationID.x;
  if (i >= pc.count) return;
  const vec3 p = position[i].xyz;
  const ivec3 c = cell_of[i].xyz;
  const uint total = MODE == 1 ? candidates[i] : 0u;
  const bool sampled = MODE == 1 && pc.keep > 0 && total > pc.keep;
  const float scale = sampled ? float(total) / float(pc.keep) : 1.0;
  uint seen = 0, written = 0;
  const uint row = MODE == 1 ? offset[i] : 0u;
  for (int dx = -1; dx <= 1; ++dx)
    for (int dy = -1; dy <= 1; ++dy)
      for (int dz = -1; dz <= 1; ++dz) {
        const uvec2 range = findCell(c + ivec3(dx, dy, dz));
        for (uint e = range.x; e < range.y; ++e) {
          const uint j = order[e];
          if (j == i) continue;
          const vec3 q = position[j].xyz;
          precise float ex = q.x - p.x;
          precise float ey = q.y - p.y;
          precise float ez = q.z - p.z;
          precise float d2 = ex * ex + ey * ey + ez * ez;
          if (d2 > pc.radius2) continue;
          if (MODE == 1) {
            const bool take = !sampled || (written < pc.keep && seen == (2u * written + 1u) * total / (2u * pc.keep));
            if (take) {
              neighbor[row + written] = j;
              weight[row + written] = kernelValue(i, j) * scale;
              ++written;
            }
          }
          ++seen;
        }
      }
  if (MODE == 0) candidates[i] = seen;
}
