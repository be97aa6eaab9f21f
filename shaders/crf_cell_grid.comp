#version 450
// The CRF's cell grid built on the device (gpu/crf/cell_grid_gpu.h; gpu::crf::buildCellGrid
// is the reference and the layout is its, word for word):
//   MODE 0 (per record): the point's cell and its sort record (cell key, index); padding
//          records past the points;
//   then the records are sorted (gpu/ops/sort.h);
//   MODE 1 (per sorted point): 1 where a cell begins, 1 where a column begins (scanned next);
//   MODE 2 (per sorted point): `order`, each point's cell index, the occupied cells and the
//          columns, with their end markers;
//   MODE 3 (per column): its 25 neighbouring columns, each by a binary search;
//   MODE 4 (per cell): in each of them, the first cell at or above z - REACH.
// Cell keys pack x, y, z (each offset by 2^20) in 21 bits, x most significant: 64 bits over
// the records' first two words.
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"

layout(local_size_x_id = 0) in;
layout(constant_id = 1) const uint MODE = 0;
layout(constant_id = 2) const int REACH = 2;  // kCellReach

layout(std430, binding = 0) readonly buffer Positions { vec4 position[]; };
layout(std430, binding = 1) buffer Cells { ivec4 cell_of[]; };  // per point; w: cell index
layout(std430, binding = 2) buffer Records { uvec4 record[]; };  // key high, key low, point
layout(std430, binding = 3) buffer CellStarts { uint cell_start[]; };  // then their scan
layout(std430, binding = 4) buffer ColumnStarts { uint column_start[]; };
layout(std430, binding = 5) readonly buffer Counts { uint counts[]; };  // cells, columns
layout(std430, binding = 6) writeonly buffer Order { uint order[]; };
struct GridCell {
  int z;
  uint begin;
  uint column;
  uint unused;
};
layout(std430, binding = 7) buffer Occupied { GridCell occupied[]; };
// Per non-empty column: x and y (offset), its first cell; then one past the last.
layout(std430, binding = 8) buffer Columns { uvec4 column[]; };
layout(std430, binding = 9) writeonly buffer FirstCells { uint first_cell[]; };
// Bit 0: a position is not finite; bit 1: a cell lies beyond the key's range.
layout(std430, binding = 10) buffer Status { uint status; };
// Per column, its 25 neighbouring columns' places (NO_CELL: none).
layout(std430, binding = 11) buffer NeighbourColumns { uint neighbour_column[]; };

layout(push_constant) uniform Push {
  uint points;
  uint records;  // the sort's length
  float cell;    // edge length, map units
} pc;

const int OFFSET = 1 << 20;  // kCoordinateOffset in gpu/crf/cell_grid.cpp
const uint NO_CELL = 0xffffffffu;
const uint COLUMNS = (2 * REACH + 1) * (2 * REACH + 1);

uvec3 keyCoordinates(uvec4 r) {
  return uvec3(r.x >> 10, ((r.x & 0x3ffu) << 11) | (r.y >> 21), r.y & 0x1fffffu);
}

bool beginsCell(uint e) {
  return e == 0 || record[e].xy != record[e - 1].xy;
}

bool beginsColumn(uint e) {
  return e == 0 || keyCoordinates(record[e]).xy != keyCoordinates(record[e - 1]).xy;
}

void cellAndKey(uint i) {
  if (i >= pc.points) {
    record[i] = uvec4(0xffffffffu);
    return;
  }
  const vec3 p = position[i].xyz;
  if (any(isnan(p)) || any(isinf(p))) {
    atomicOr(status, 1u);
    return;
  }
  precise vec3 scaled = p / pc.cell;
  const vec3 c = floor(scaled);
  if (any(greaterThanEqual(abs(c), vec3(float(OFFSET - 2 * REACH))))) {
    atomicOr(status, 2u);
    return;
  }
  const ivec3 ci = ivec3(c);
  cell_of[i] = ivec4(ci, 0);
  const uvec3 k = uvec3(ci + OFFSET);
  record[i] = uvec4((k.x << 10) | (k.y >> 11), (k.y << 21) | k.z, i, 0u);
}

void fill(uint e) {
  const uint cell = cell_start[e] + (beginsCell(e) ? 1u : 0u) - 1u;
  const uint col = column_start[e] + (beginsColumn(e) ? 1u : 0u) - 1u;
  const uvec4 r = record[e];
  order[e] = r.z;
  cell_of[r.z].w = int(cell);
  const uvec3 k = keyCoordinates(r);
  if (beginsCell(e)) occupied[cell] = GridCell(int(k.z) - OFFSET, e, col, 0u);
  if (beginsColumn(e)) column[col] = uvec4(k.x, k.y, cell, 0u);
  if (e == 0) {
    occupied[counts[0]] = GridCell(0x7fffffff, pc.points, NO_CELL, 0u);
    column[counts[1]] = uvec4(0xffffffffu, 0xffffffffu, counts[0], 0u);
  }
}

bool columnBefore(uvec4 c, uvec2 xy) {
  return c.x < xy.x || (c.x == xy.x && c.y < xy.y);
}

// A column's 25 neighbouring columns, by binary search (NO_CELL where empty): its cells
// share them.
void neighbourColumns(uint c) {
  const uvec2 xy = column[c].xy;
  const uint columns = counts[1];
  uint slot = 0;
  for (int dx = -REACH; dx <= REACH; ++dx)
    for (int dy = -REACH; dy <= REACH; ++dy, ++slot) {
      const uvec2 target = uvec2(ivec2(xy) + ivec2(dx, dy));
      uint low = 0, high = columns;  // the first column not before the target
      while (low < high) {
        const uint mid = (low + high) / 2;
        if (columnBefore(column[mid], target)) low = mid + 1; else high = mid;
      }
      neighbour_column[c * COLUMNS + slot] =
          low < columns && column[low].xy == target ? low : NO_CELL;
    }
}

// A cell's entries: in each neighbouring column, the first cell at or above z - REACH.
void neighbourTable(uint k) {
  const GridCell own = occupied[k];
  for (uint slot = 0; slot < COLUMNS; ++slot) {
    const uint c = neighbour_column[own.column * COLUMNS + slot];
    uint found = NO_CELL;
    if (c != NO_CELL) {
      uint a = column[c].z;
      const uint last = column[c + 1].z;  // its cells are [a, last)
      while (a < last && occupied[a].z < own.z - REACH) ++a;  // columns hold few cells
      if (a < last) found = a;
    }
    first_cell[k * COLUMNS + slot] = found;
  }
}

void main() {
  const uint i = linearWorkgroupIndex() * gl_WorkGroupSize.x + gl_LocalInvocationID.x;
  if (MODE == 0) {
    if (i < pc.records) cellAndKey(i);
  } else if (MODE == 1) {
    if (i < pc.points) {
      cell_start[i] = beginsCell(i) ? 1u : 0u;
      column_start[i] = beginsColumn(i) ? 1u : 0u;
    }
  } else if (MODE == 2) {
    if (i < pc.points) fill(i);
  } else if (MODE == 3) {
    if (i < counts[1]) neighbourColumns(i);
  } else if (i < counts[0]) {
    neighbourTable(i);
  }
}
