// The CRF's spatial index: points binned into cubic cells half a truncation radius wide and
// sorted by cell (x, y, z) then index, so that a column of cells (fixed x, y) is one run of
// `order` and any run of z cells within it is one contiguous range. A point's candidates
// — every point in the cells that its radius sphere touches — are then at most 25 ranges
// (5 x 5 columns, each cut to the z cells the sphere reaches). Where those ranges start and
// end depends only on the point's cell and the z cells cut, so every cell carries a table
// of them, made once: a point reads two entries per column and never searches. That is what
// lets the neighbour graph sample K candidates in O(K) instead of scanning thousands (a map
// holds hundreds of points per cell, so the table is small: 920 cells for the 400 k-point
// benchmark room).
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
// Bounds per column of a cell's table: where the cells z - reach .. z + reach + 1 of the
// column begin in `order` (the last one ends the range of z + reach).
inline constexpr int kZBounds = 2 * kCellReach + 2;
inline constexpr int kBoundsPerCell = kMaxCandidateRanges * kZBounds;

struct CellGrid {
  float radius = 0;                     // map units
  float cell = 0;                       // edge length: radius / kCellsPerRadius
  std::vector<Eigen::Array3i> cell_of;  // per point
  std::vector<uint32_t> cell_index;     // per point: its cell's place among the non-empty cells
  std::vector<uint32_t> order;          // points sorted by cell (x, y, z), then index
  // Per non-empty cell (x, y, z), in sorted order, and per column (x + dx, y + dy), dx then dy
  // ascending from -kCellReach: kZBounds positions in `order`, the t-th where the column's
  // cells with z' >= z - kCellReach + t begin (the column's end if none; 0 for all of them
  // if the column is empty). Cells z_low .. z_high of that column are then the range
  // [bound(z_low), bound(z_high + 1)).
  std::vector<uint32_t> bounds;  // cells x kBoundsPerCell

  size_t cells() const { return bounds.size() / kBoundsPerCell; }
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
