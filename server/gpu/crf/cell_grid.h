// The CRF's spatial index: points binned into cubic cells half a truncation radius wide and
// sorted by cell (x, y, z) then index, so that a column of cells (fixed x, y) is one run of
// `order` and any run of z cells within it is one contiguous range. A point's candidates
// — every point in the cells that its radius sphere touches — are then at most 25 ranges
// (5 x 5 columns, each cut to the z cells the sphere reaches). Every cell carries, for each
// of its 25 neighbouring columns, that column's first cell at or above its own z - reach, so
// a point finds each range by stepping over at most a few cells and never searches. That
// is what lets the neighbour graph sample K candidates in O(K) instead of scanning thousands;
// the table is 25 entries a cell (132 k cells, 13 MB, for the densecrf anchor's 400 k-point
// room at its kernel 1).
//
// shaders/crf_graph.comp mirrors candidateRanges and sampleIndex exactly (same float
// operations, `precise` there, no fused multiply-add here), so both find the same candidates.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <vector>

namespace semap::gpu::crf {

// Cells per radius: a sphere then touches at most 5 cells along each axis. Finer cells fit
// the sphere better (fewer candidates outside the radius) but cost more lookups; at 2 about
// 60 % of a surface's candidates lie within the radius.
inline constexpr int kCellsPerRadius = 2;
inline constexpr int kCellReach = kCellsPerRadius;  // cells searched either side of a point's
inline constexpr int kMaxCandidateRanges = (2 * kCellReach + 1) * (2 * kCellReach + 1);
inline constexpr uint32_t kNoCell = 0xffffffffu;

// A non-empty cell, as the GPU reads it (16 bytes).
struct GridCell {
  int32_t z;
  uint32_t begin;   // where its points begin in `order`
  uint32_t column;  // its column's place among the non-empty columns
  uint32_t unused;
};

struct CellGrid {
  float radius = 0;                     // map units
  float cell = 0;                       // edge length: radius / kCellsPerRadius
  std::vector<Eigen::Array3i> cell_of;  // per point
  std::vector<uint32_t> cell_index;     // per point: its cell's place among the non-empty cells
  std::vector<uint32_t> order;          // points sorted by cell (x, y, z), then index
  // The non-empty cells in sorted order, then one that ends every column: it begins at the
  // number of points, lies in no column (kNoCell) and above every z.
  std::vector<GridCell> occupied;
  // Per non-empty cell (x, y, z), in sorted order, and per column (x + dx, y + dy), dx then dy
  // ascending from -kCellReach: the column's first cell with z' >= z - kCellReach, or kNoCell
  // if it has none (or no cells at all).
  std::vector<uint32_t> first_cell;  // cells x kMaxCandidateRanges

  size_t cells() const { return first_cell.size() / kMaxCandidateRanges; }
};

CellGrid buildCellGrid(const std::vector<Eigen::Vector3f>& position, double radius);

// A point's candidates: consecutive ranges of grid.order in a fixed order (columns x then y
// ascending), `total` points in all, the point itself among them.
struct CandidateRanges {
  int count = 0;
  uint32_t total = 0;
  std::array<uint32_t, kMaxCandidateRanges> begin{}, end{};
};
// The candidates of point `i`, at `point`.
CandidateRanges candidateRanges(const CellGrid& grid, const Eigen::Vector3f& point, size_t i);

// The t-th of `samples` candidates spread evenly over `total` (sample t stands for the
// candidates around position floor((t + 1/2) total / samples)), in 32-bit integers as on the
// GPU: samples <= 1024.
inline uint32_t sampleIndex(uint32_t t, uint32_t total, uint32_t samples) {
  const uint32_t twice = 2 * samples, whole = total / twice, rest = total % twice;
  return (2 * t + 1) * whole + ((2 * t + 1) * rest) / twice;
}

// Largest max_neighbours that sampleIndex's 32-bit arithmetic allows.
inline constexpr int kMaxSampledNeighbours = 1024;

// Calls visit(e) for the positions e of grid.order that a row tests: sampleIndex(t, total,
// samples) for t = 0 .. samples - 1 among the candidates in range order (all of them when
// samples = total). The next position is stepped on in integers, range by range, without a
// division per sample, exactly as shaders/crf_graph.comp walks them.
template <typename Visit>
void forEachSampledCandidate(const CandidateRanges& ranges, uint32_t samples, Visit&& visit) {
  if (samples == 0) return;
  const uint32_t total = ranges.total, twice = 2 * samples;
  uint32_t at = total / twice, rest = total % twice;  // sample 0's position, its remainder
  const uint32_t step = total / samples, step_rest = 2 * (total % samples);
  uint32_t left = samples, start = 0;  // start: candidates in the ranges before this one
  for (int r = 0; r < ranges.count; ++r) {
    const uint32_t end = start + (ranges.end[r] - ranges.begin[r]);
    for (; left > 0 && at < end; --left) {
      visit(ranges.begin[r] + (at - start));
      at += step;
      rest += step_rest;
      if (rest >= twice) ++at, rest -= twice;
    }
    start = end;
  }
}

}  // namespace semap::gpu::crf
