#version 450
// The CRF's neighbour graph, one point per thread (gpu::crf::buildNeighbourGraph is the
// reference and keeps exactly the same neighbours, in the same order):
//   MODE 0: count the neighbours point i keeps (no cap: rows of any length);
//   MODE 1: write them at offset[i] (a scan of the counts), with their kernel values, and
//           the row's sum of kernel values;
//   MODE 3: with a cap `keep`, as MODE 1 but into row i's `keep` slots at i * keep, writing
//           the row's length: one pass over the candidates, and the rows stay where they are
//           (gpu/crf/device_graph.h: a slotted slice);
//   MODE 2: normalise: "after" row scale 1 / sum, or "symmetric" k / sqrt(d_i d_j).
// Candidates (gpu/crf/cell_grid.h): the points of the cells that i's radius sphere touches,
// at most 25 ranges of the cell-sorted order, found from the table of i's cell — once to
// count them, once to walk them. Stratified: with more than `keep` of them, `keep` spread
// evenly are tested (each standing for total / keep), otherwise all are. Either way a
// candidate is kept when it is not i and lies within the radius. Strongest: of all
// candidates within the radius, the `keep` largest kernel values. Gaps and distances are
// `precise` float, as in the reference.
//
// Written for lavapipe as much as for GPUs: it runs 8 points in the lanes of one vector and
// executes both sides of every branch, so the walk has no per-point arrays indexed by a
// per-point variable and no division per sample.
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"

layout(local_size_x_id = 0) in;
// 0 count, 1 fill, 2 normalise, 3 fill slots (see the passes above)
layout(constant_id = 1) const uint MODE = 0;
const bool FILLING = MODE == 1 || MODE == 3;
layout(constant_id = 2) const uint FEATURES = 3;  // length of the kernel's feature vector
layout(constant_id = 3) const int REACH = 2;      // cells searched either side (kCellReach)
// 1: keep the `keep` strongest within the radius; 0: stratified (NeighbourSampling)
layout(constant_id = 4) const uint STRONGEST = 0;
// The rows kept as heaps of the strongest: only with a cap, so only in MODE 3.
const bool HEAP = STRONGEST == 1 && MODE == 3;

layout(std430, binding = 0) readonly buffer Positions { vec4 position[]; };
// The point's cell (x, y, z) and, in w, its index in the cell table.
layout(std430, binding = 1) readonly buffer Cells { ivec4 cell_of[]; };
layout(std430, binding = 2) readonly buffer Order { uint order[]; };
// CellGrid::first_cell: per cell, for each of its 25 neighbouring columns, that column's
// first cell at or above z - REACH (NO_CELL if none).
layout(std430, binding = 3) readonly buffer FirstCells { uint first_cell[]; };
// Features in vec4 groups, padded with zeros: a neighbour's are read with few vector loads.
layout(std430, binding = 4) readonly buffer Features { vec4 feature[]; };  // N x FEATURE_GROUPS
// The slice's rows: MODE 0 writes counts, a scan makes them offsets from the slice's first
// edge; MODE 3 writes lengths (the row itself is at r * keep).
layout(std430, binding = 5) buffer Rows { uint row[]; };
layout(std430, binding = 6) buffer Index { uint neighbour[]; };
layout(std430, binding = 7) buffer Weight { float weight[]; };
layout(std430, binding = 8) buffer Degree { float degree[]; };
layout(std430, binding = 9) writeonly buffer RowScale { float row_scale[]; };
// CellGrid::occupied: the non-empty cells (z, where they begin in `order`, their column),
// then one past the last that begins at N in no column.
struct GridCell {
  int z;
  uint begin;
  uint column;
  uint unused;
};
layout(std430, binding = 10) readonly buffer Occupied { GridCell occupied[]; };

layout(push_constant) uniform Push {
  uint first;            // the slice's first point (gpu/crf/device_graph.h)
  uint count;            // its points
  uint keep;             // max_neighbours; 0 = all
  uint normalisation;    // 0 none, 1 symmetric, 2 after, 3 mean (gpu::crf::Normalisation)
  float radius2;         // squared radius, map units
  float cell;            // cell edge, map units
  float inv_2_theta_p2;  // 1 / (2 theta_p^2)
  float inv_2_theta_g2;  // 1 / (2 theta_g^2)
  float mean_scale;      // "mean": points / sum of every row's kernel sum
} pc;

const uint COLUMNS = (2 * REACH + 1) * (2 * REACH + 1);  // kMaxCandidateRanges
const uint NO_CELL = 0xffffffffu;                          // kNoCell
const uint FEATURE_GROUPS = (FEATURES + 3) / 4;

// As axisGap in gpu/crf/cell_grid.cpp.
float axisGap(float p, int c, int own) {
  precise float gap = 0.0;
  if (c < own) gap = p - float(c + 1) * pc.cell;
  if (c > own) gap = float(c) * pc.cell - p;
  return gap;
}

// The candidates of column (c.x + dx, c.y + dy): a range [x, y) of `order`, empty where the
// sphere misses the column. `slot` is the column's entry in first_cell. As one step of
// candidateRanges in gpu/crf/cell_grid.cpp; its walks take at most REACH and 2 REACH + 1
// steps, so they are loops of a fixed count here.
uvec2 columnRange(vec3 p, ivec3 c, int dx, int dy, uint slot) {
  precise float gx = axisGap(p.x, c.x + dx, c.x);
  precise float gy = axisGap(p.y, c.y + dy, c.y);
  precise float gxy = gx * gx + gy * gy;
  const uint first = first_cell[slot];
  if (gxy > pc.radius2 || first == NO_CELL) return uvec2(0, 0);
  int low = 0, high = 0;  // the z cells reached, as offsets from c.z
  for (int dz = 1; dz <= REACH; ++dz) {
    precise float gz = axisGap(p.z, c.z - dz, c.z);
    precise float d2 = gxy + gz * gz;
    if (d2 <= pc.radius2) low = -dz;
  }
  for (int dz = 1; dz <= REACH; ++dz) {
    precise float gz = axisGap(p.z, c.z + dz, c.z);
    precise float d2 = gxy + gz * gz;
    if (d2 <= pc.radius2) high = dz;
  }
  uint k = first;
  const uint column = occupied[first].column;
  for (int s = 0; s < REACH; ++s)
    if (occupied[k].column == column && occupied[k].z < c.z + low) ++k;
  const uint begin = occupied[k].begin;
  for (int s = 0; s <= 2 * REACH; ++s)
    if (occupied[k].column == column && occupied[k].z <= c.z + high) ++k;
  return uvec2(begin, occupied[k].begin);
}

uint candidateTotal(vec3 p, ivec4 cell) {
  uint total = 0, slot = uint(cell.w) * COLUMNS;
  for (int dx = -REACH; dx <= REACH; ++dx)
    for (int dy = -REACH; dy <= REACH; ++dy, ++slot) {
      const uvec2 range = columnRange(p, cell.xyz, dx, dy, slot);
      total += range.y - range.x;
    }
  return total;
}

vec4 own_feature[FEATURE_GROUPS];  // point i's, loaded once

float kernelValue(vec3 p, vec3 q, uint j) {
  precise vec3 d = p - q;
  precise float dp = d.x * d.x + d.y * d.y + d.z * d.z;
  precise float dg = 0.0;
  for (uint g = 0; g < FEATURE_GROUPS; ++g) {
    precise vec4 e = own_feature[g] - feature[j * FEATURE_GROUPS + g];
    dg += e.x * e.x + e.y * e.y + e.z * e.z + e.w * e.w;
  }
  return exp(-dp * pc.inv_2_theta_p2 - dg * pc.inv_2_theta_g2);
}

bool withinRadius(vec3 p, vec3 q) {
  precise float ex = q.x - p.x;
  precise float ey = q.y - p.y;
  precise float ez = q.z - p.z;
  precise float d2 = ex * ex + ey * ey + ez * ez;
  return d2 <= pc.radius2;
}

uint out_row = 0;    // filling: the row's first edge
uint kept = 0;       // neighbours kept so far
float kept_sum = 0.0;

void swapSlots(uint a, uint b) {
  const uint j = neighbour[out_row + a];
  const float w = weight[out_row + a];
  neighbour[out_row + a] = neighbour[out_row + b];
  weight[out_row + a] = weight[out_row + b];
  neighbour[out_row + b] = j;
  weight[out_row + b] = w;
}

// Restores the max-heap on index below `at` within the first `size` slots.
void siftByIndex(uint at, uint size) {
  for (;;) {
    uint child = 2 * at + 1;
    if (child >= size) return;
    if (child + 1 < size && neighbour[out_row + child + 1] > neighbour[out_row + child]) ++child;
    if (neighbour[out_row + at] >= neighbour[out_row + child]) return;
    swapSlots(at, child);
    at = child;
  }
}

// "Strongest": the row's `keep` slots hold a binary heap whose root is the weakest kept
// neighbour (smallest kernel value; on a tie the larger index), so every candidate costs
// O(log K); the row is then heap-sorted into ascending index order, as the reference keeps it.
bool weaker(float wa, uint ja, float wb, uint jb) { return wa < wb || (wa == wb && ja > jb); }

void offerStrongest(uint j, float w) {
  uint at;
  if (kept < pc.keep) {
    at = kept++;
    while (at > 0) {  // sift up past stronger parents
      const uint parent = (at - 1) / 2;
      if (!weaker(w, j, weight[out_row + parent], neighbour[out_row + parent])) break;
      weight[out_row + at] = weight[out_row + parent];
      neighbour[out_row + at] = neighbour[out_row + parent];
      at = parent;
    }
  } else if (weaker(weight[out_row], neighbour[out_row], w, j)) {
    at = 0;  // replace the weakest, sift down past weaker children
    for (;;) {
      uint child = 2 * at + 1;
      if (child >= pc.keep) break;
      if (child + 1 < pc.keep && weaker(weight[out_row + child + 1], neighbour[out_row + child + 1],
                                         weight[out_row + child], neighbour[out_row + child]))
        ++child;
      if (!weaker(weight[out_row + child], neighbour[out_row + child], w, j)) break;
      weight[out_row + at] = weight[out_row + child];
      neighbour[out_row + at] = neighbour[out_row + child];
      at = child;
    }
  } else {
    return;
  }
  weight[out_row + at] = w;
  neighbour[out_row + at] = j;
}

// Heap sort by index (a max-heap on the index, its root swapped to the end each round) and
// the row's kernel sum.
void finishStrongest() {
  for (uint start = kept / 2; start-- > 0;) siftByIndex(start, kept);
  for (uint end = kept; end > 1; --end) {
    swapSlots(0, end - 1);
    siftByIndex(0, end - 1);
  }
  for (uint k = 0; k < kept; ++k) kept_sum += weight[out_row + k];
}

// Candidate j of point i (at p): kept when it is another point within the radius.
void offer(uint i, vec3 p, uint j, float scale) {
  if (j == i) return;
  const vec3 q = position[j].xyz;
  if (!withinRadius(p, q)) return;
  if (HEAP) {
    offerStrongest(j, kernelValue(p, q, j));
  } else if (FILLING) {
    const float w = kernelValue(p, q, j) * scale;
    neighbour[out_row + kept] = j;
    weight[out_row + kept] = w;
    kept_sum += w;
    ++kept;
  } else {
    ++kept;
  }
}

// Offers the `samples` candidates that sampleIndex picks out of `total` (all of them when
// samples = total), column by column, as forEachSampledCandidate in gpu/crf/cell_grid.h: the
// position of the next sample is stepped on in integers, without a division per sample.
void walkCandidates(uint i, vec3 p, ivec4 cell, uint total, uint samples, float scale) {
  if (samples == 0) return;
  const uint twice = 2u * samples;
  uint at = total / twice, rest = total % twice;  // sample 0's position, and its remainder
  const uint step = total / samples, step_rest = 2u * (total % samples);
  uint left = samples;
  uint start = 0;  // candidates in the columns before this one
  uint slot = uint(cell.w) * COLUMNS;
  for (int dx = -REACH; dx <= REACH; ++dx)
    for (int dy = -REACH; dy <= REACH; ++dy, ++slot) {
      const uvec2 range = columnRange(p, cell.xyz, dx, dy, slot);
      const uint end = start + (range.y - range.x);
      for (; left > 0 && at < end; --left) {
        offer(i, p, order[range.x + (at - start)], scale);
        at += step;
        rest += step_rest;
        if (rest >= twice) {
          ++at;
          rest -= twice;
        }
      }
      start = end;
    }
}

void normalise(uint i, uint r) {
  if (pc.normalisation == 2u) {
    const float d = degree[i];
    row_scale[i] = d > 0.0 ? 1.0 / d : 0.0;
    return;
  }
  row_scale[i] = pc.normalisation == 3u ? pc.mean_scale : 1.0;
  if (pc.normalisation != 1u) return;
  const float di = degree[i];
  const uint begin = pc.keep > 0 ? r * pc.keep : row[r];
  const uint end = pc.keep > 0 ? begin + row[r] : row[r + 1];
  for (uint e = begin; e < end; ++e) {
    // Reads only neighbours' degrees and writes only this row: no race.
    const float d = di * degree[neighbour[e]];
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
  const vec3 p = position[i].xyz;
  const ivec4 cell = cell_of[i];
  const uint total = candidateTotal(p, cell);
  if (FILLING) {
    out_row = MODE == 1 ? row[r] : r * pc.keep;
    for (uint g = 0; g < FEATURE_GROUPS; ++g) own_feature[g] = feature[i * FEATURE_GROUPS + g];
  }
  const bool sampled = STRONGEST == 0 && pc.keep > 0 && total > pc.keep;
  walkCandidates(i, p, cell, total, sampled ? pc.keep : total,
                 sampled ? float(total) / float(pc.keep) : 1.0);
  if (HEAP) finishStrongest();
  if (MODE == 0 || MODE == 3) row[r] = kept;
  if (FILLING) degree[i] = kept_sum;
}
