#version 450
// The CRF's neighbour graph, one point per thread (gpu::crf::buildNeighborGraph is the
// reference and keeps exactly the same neighbours, in the same order):
//   MODE 0: count the neighbours point i keeps;
//   MODE 1: write them at offset[i] (a scan of the counts), with their kernel values, and
//           the row's sum of kernel values;
//   MODE 3: as MODE 1 but into `keep` slots per row and writing the row's length — with a
//           cap on the row, one pass over the candidates instead of two;
//   MODE 4: compact the slots into the rows at offset[i] (a scan of the lengths);
//   MODE 2: normalise: "after" row scale 1 / sum, or "symmetric" k / sqrt(d_i d_j).
// Candidates (gpu/crf/cell_grid.h): the points of the cells that i's radius sphere touches,
// at most 25 ranges of the cell-sorted order found by column lookups in a host-built hash
// table and binary searches over the column's cells. Stratified: with more than `keep` of
// them, `keep` spread evenly are tested (each standing for total / keep), otherwise all are.
// Either way a candidate is kept when it is not i and lies within the radius. Strongest: of
// all candidates within the radius, the `keep` largest kernel values. Gaps and distances are
// `precise` float, as in the reference.
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"

layout(local_size_x_id = 0) in;
// 0 count, 1 fill, 2 normalise, 3 fill slots, 4 compact slots (see the passes above)
layout(constant_id = 1) const uint MODE = 0;
const bool FILLING = MODE == 1 || MODE == 3;
layout(constant_id = 2) const uint FEATURES = 3;  // length of the kernel's feature vector
layout(constant_id = 3) const int REACH = 2;      // cells searched either side (kCellReach)

layout(std430, binding = 0) readonly buffer Positions { vec4 position[]; };
layout(std430, binding = 1) readonly buffer Cells { ivec4 cell_of[]; };
layout(std430, binding = 2) readonly buffer Order { uint order[]; };
// Column table entries: (x word, y word, first cell, end cell); x word 0xffffffff = empty.
layout(std430, binding = 3) readonly buffer Columns { uvec4 column[]; };
layout(std430, binding = 4) readonly buffer CellZ { int cell_z[]; };
layout(std430, binding = 5) readonly buffer CellBegin { uint cell_begin[]; };  // cells + 1
// Features in vec4 groups, padded with zeros: a neighbour's are read with few vector loads.
layout(std430, binding = 6) readonly buffer Features { vec4 feature[]; };  // N x FEATURE_GROUPS
// The slice's rows: MODE 0 writes counts, a scan makes them offsets from the slice's first edge.
layout(std430, binding = 7) buffer Rows { uint row[]; };
layout(std430, binding = 8) buffer Index { uint neighbor[]; };
layout(std430, binding = 9) buffer Weight { float weight[]; };
layout(std430, binding = 10) buffer Degree { float degree[]; };
layout(std430, binding = 11) writeonly buffer RowScale { float row_scale[]; };
// MODE 3 writes a row's neighbours into `keep` slots at r * keep (bindings 8 and 9), MODE 4
// reads them from here.
layout(std430, binding = 12) readonly buffer SlotIndex { uint slot_neighbor[]; };
layout(std430, binding = 13) readonly buffer SlotWeight { float slot_weight[]; };

layout(push_constant) uniform Push {
  uint first;            // the slice's first point (gpu/crf/device_graph.h)
  uint count;            // its points
  uint table_mask;       // column table size - 1 (a power of two)
  uint keep;             // max_neighbors; 0 = all
  uint normalization;    // 0 none, 1 symmetric, 2 after, 3 mean (gpu::crf::Normalization)
  uint strongest;        // 1: keep the `keep` strongest within the radius; 0: stratified
  float radius2;         // squared radius, map units
  float cell;            // cell edge, map units
  float inv_2_theta_p2;  // 1 / (2 theta_p^2)
  float inv_2_theta_g2;  // 1 / (2 theta_g^2)
  float mean_scale;      // "mean": points / sum of every row's kernel sum
} pc;

const int kMaxRanges = (2 * REACH + 1) * (2 * REACH + 1);
const uint FEATURE_GROUPS = (FEATURES + 3) / 4;

// Must match CellGrid::columnWords and the host's table hash (gpu/crf/crf_graph_gpu.cpp).
uint tableSlot(uvec2 key) { return (key.y * 0x9E3779B1u ^ key.x * 0x85EBCA77u) & pc.table_mask; }

// The column's cells [first, end), or an empty range.
uvec2 findColumn(int x, int y) {
  const uvec2 key = uvec2(uint(x + (1 << 20)), uint(y + (1 << 20)));
  uint slot = tableSlot(key);
  for (uint probe = 0; probe <= pc.table_mask; ++probe) {
    const uvec4 e = column[slot];
    if (e.x == 0xffffffffu) return uvec2(0, 0);
    if (e.x == key.x && e.y == key.y) return e.zw;
    slot = (slot + 1) & pc.table_mask;
  }
  return uvec2(0, 0);
}

// First cell in [first, end) whose z is >= z (lower bound) or > z (upper bound).
uint searchZ(uint first, uint end, int z, bool upper) {
  while (first < end) {
    const uint middle = first + (end - first) / 2;
    const int v = cell_z[middle];
    if (v < z || (upper && v == z)) first = middle + 1; else end = middle;
  }
  return first;
}

// As axisGap in gpu/crf/cell_grid.cpp.
float axisGap(float p, int c, int own) {
  precise float gap = 0.0;
  if (c < own) gap = p - float(c + 1) * pc.cell;
  if (c > own) gap = float(c) * pc.cell - p;
  return gap;
}

uint range_begin[kMaxRanges], range_end[kMaxRanges];
int ranges = 0;
uint total = 0;

// As candidateRanges in gpu/crf/cell_grid.cpp.
void findCandidates(vec3 p, ivec3 c) {
  for (int dx = -REACH; dx <= REACH; ++dx) {
    precise float gx = axisGap(p.x, c.x + dx, c.x);
    for (int dy = -REACH; dy <= REACH; ++dy) {
      precise float gy = axisGap(p.y, c.y + dy, c.y);
      precise float gxy = gx * gx + gy * gy;
      if (gxy > pc.radius2) continue;
      int z_low = c.z, z_high = c.z;
      for (int dz = 1; dz <= REACH; ++dz) {
        precise float gz = axisGap(p.z, c.z - dz, c.z);
        precise float d2 = gxy + gz * gz;
        if (d2 <= pc.radius2) z_low = c.z - dz;
      }
      for (int dz = 1; dz <= REACH; ++dz) {
        precise float gz = axisGap(p.z, c.z + dz, c.z);
        precise float d2 = gxy + gz * gz;
        if (d2 <= pc.radius2) z_high = c.z + dz;
      }
      const uvec2 cells = findColumn(c.x + dx, c.y + dy);
      if (cells.x == cells.y) continue;
      const uint lo = searchZ(cells.x, cells.y, z_low, false);
      const uint hi = searchZ(lo, cells.y, z_high, true);
      if (lo == hi) continue;
      range_begin[ranges] = cell_begin[lo];
      range_end[ranges] = cell_begin[hi];
      total += range_end[ranges] - range_begin[ranges];
      ++ranges;
    }
  }
}

// As sampleIndex in gpu/crf/cell_grid.h.
uint sampleIndex(uint t, uint samples) {
  const uint twice = 2u * samples, whole = total / twice, rest = total % twice;
  return (2u * t + 1u) * whole + ((2u * t + 1u) * rest) / twice;
}

vec4 own_feature[FEATURE_GROUPS];  // point i's, loaded once

float kernelValue(vec3 p, uint j) {
  precise vec3 d = p - position[j].xyz;
  precise float dp = d.x * d.x + d.y * d.y + d.z * d.z;
  precise float dg = 0.0;
  for (uint g = 0; g < FEATURE_GROUPS; ++g) {
    precise vec4 e = own_feature[g] - feature[j * FEATURE_GROUPS + g];
    dg += e.x * e.x + e.y * e.y + e.z * e.z + e.w * e.w;
  }
  return exp(-dp * pc.inv_2_theta_p2 - dg * pc.inv_2_theta_g2);
}

bool withinRadius(vec3 p, uint j) {
  const vec3 q = position[j].xyz;
  precise float ex = q.x - p.x;
  precise float ey = q.y - p.y;
  precise float ez = q.z - p.z;
  precise float d2 = ex * ex + ey * ey + ez * ez;
  return d2 <= pc.radius2;
}

uint out_row = 0;  // filling: the row's first edge

void swapSlots(uint a, uint b) {
  const uint j = neighbor[out_row + a];
  const float w = weight[out_row + a];
  neighbor[out_row + a] = neighbor[out_row + b];
  weight[out_row + a] = weight[out_row + b];
  neighbor[out_row + b] = j;
  weight[out_row + b] = w;
}

// Restores the max-heap on index below `at` within the first `size` slots.
void siftByIndex(uint at, uint size) {
  for (;;) {
    uint child = 2 * at + 1;
    if (child >= size) return;
    if (child + 1 < size && neighbor[out_row + child + 1] > neighbor[out_row + child]) ++child;
    if (neighbor[out_row + at] >= neighbor[out_row + child]) return;
    swapSlots(at, child);
    at = child;
  }
}

uint kept = 0;
float kept_sum = 0.0;

void offer(uint i, vec3 p, uint j, float scale) {
  if (j == i || !withinRadius(p, j)) return;
  if (FILLING) {
    const float w = kernelValue(p, j) * scale;
    neighbor[out_row + kept] = j;
    weight[out_row + kept] = w;
    kept_sum += w;
  }
  ++kept;
}

// "Strongest": the row's `size` slots hold a binary heap whose root is the weakest kept
// neighbour (smallest kernel value; on a tie the larger index), so every candidate costs
// O(log K); the row is then heap-sorted into ascending index order, as the reference keeps it.
bool weaker(float wa, uint ja, float wb, uint jb) { return wa < wb || (wa == wb && ja > jb); }

// Returns how many it keeps: min(candidates within the radius, capacity).
uint keepStrongest(uint i, vec3 p, uint capacity) {
  uint held = 0;
  for (int k = 0; k < ranges; ++k)
    for (uint e = range_begin[k]; e < range_end[k]; ++e) {
      const uint j = order[e];
      if (j == i || !withinRadius(p, j)) continue;
      const float w = kernelValue(p, j);
      uint at;
      if (held < capacity) {
        at = held++;
        while (at > 0) {  // sift up past stronger parents
          const uint parent = (at - 1) / 2;
          if (!weaker(w, j, weight[out_row + parent], neighbor[out_row + parent])) break;
          weight[out_row + at] = weight[out_row + parent];
          neighbor[out_row + at] = neighbor[out_row + parent];
          at = parent;
        }
      } else if (capacity > 0 && weaker(weight[out_row], neighbor[out_row], w, j)) {
        at = 0;  // replace the weakest, sift down past weaker children
        for (;;) {
          uint child = 2 * at + 1;
          if (child >= capacity) break;
          if (child + 1 < capacity && weaker(weight[out_row + child + 1], neighbor[out_row + child + 1],
                                         weight[out_row + child], neighbor[out_row + child]))
            ++child;
          if (!weaker(weight[out_row + child], neighbor[out_row + child], w, j)) break;
          weight[out_row + at] = weight[out_row + child];
          neighbor[out_row + at] = neighbor[out_row + child];
          at = child;
        }
      } else {
        continue;
      }
      weight[out_row + at] = w;
      neighbor[out_row + at] = j;
    }
  // Heap sort by index: a max-heap on the index, its root swapped to the end each round.
  for (uint start = held / 2; start-- > 0;) siftByIndex(start, held);
  for (uint end = held; end > 1; --end) {
    swapSlots(0, end - 1);
    siftByIndex(0, end - 1);
  }
  for (uint k = 0; k < held; ++k) kept_sum += weight[out_row + k];
  return held;
}

void compact(uint r) {
  const uint from = r * pc.keep;
  for (uint e = row[r]; e < row[r + 1]; ++e) {
    neighbor[e] = slot_neighbor[from + e - row[r]];
    weight[e] = slot_weight[from + e - row[r]];
  }
}

void normalise(uint i, uint r) {
  if (pc.normalization == 2u) {
    const float d = degree[i];
    row_scale[i] = d > 0.0 ? 1.0 / d : 0.0;
    return;
  }
  row_scale[i] = pc.normalization == 3u ? pc.mean_scale : 1.0;
  if (pc.normalization != 1u) return;
  const float di = degree[i];
  for (uint e = row[r]; e < row[r + 1]; ++e) {
    // Reads only neighbours' degrees and writes only this row: no race.
    const float d = di * degree[neighbor[e]];
    weight[e] = d > 0.0 ? weight[e] / sqrt(d) : 0.0;
  }
}

void main() {
  const uint r = linearWorkgroupIndex() * gl_WorkGroupSize.x + gl_LocalInvocationID.x;
  if (r >= pc.count) return;
  const uint i = pc.first + r;  // the point; r is its row in the slice
  if (MODE == 2) {
    normalise(i, r);
    return;
  }
  if (MODE == 4) {
    compact(r);
    return;
  }
  const vec3 p = position[i].xyz;
  findCandidates(p, cell_of[i].xyz);
  if (FILLING) {
    out_row = MODE == 1 ? row[r] : r * pc.keep;
    for (uint g = 0; g < FEATURE_GROUPS; ++g) own_feature[g] = feature[i * FEATURE_GROUPS + g];
  }
  if (pc.strongest == 1u && pc.keep > 0) {
    if (MODE == 0) {
      for (int k = 0; k < ranges; ++k)
        for (uint e = range_begin[k]; e < range_end[k]; ++e) {
          const uint j = order[e];
          if (j != i && withinRadius(p, j)) ++kept;
        }
      kept = min(kept, pc.keep);
    } else {
      kept = keepStrongest(i, p, MODE == 1 ? row[r + 1] - row[r] : pc.keep);
    }
  } else if (pc.keep > 0 && total > pc.keep) {
    const float scale = float(total) / float(pc.keep);
    int range = 0;
    uint range_start = 0;  // candidates in the ranges before `range`
    for (uint t = 0; t < pc.keep; ++t) {
      const uint s = sampleIndex(t, pc.keep);
      while (s - range_start >= range_end[range] - range_begin[range]) {
        range_start += range_end[range] - range_begin[range];
        ++range;
      }
      offer(i, p, order[range_begin[range] + (s - range_start)], scale);
    }
  } else {
    for (int k = 0; k < ranges; ++k)
      for (uint e = range_begin[k]; e < range_end[k]; ++e) offer(i, p, order[e], 1.0);
  }
  if (MODE == 0 || MODE == 3) row[r] = kept;
  if (FILLING) degree[i] = kept_sum;
}
