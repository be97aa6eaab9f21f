// The CRF's spatial index: points binned into cubic cells half a truncation radius wide and
// sorted by cell (x, y, z) then index, so that a column of cells (fixed x, y) is one run of
// `order` and any run of z cells within it is one contiguous range. A point's candidates
// — every point in the cells that its radius sphere touches — are then at most 25 ranges
// (5 x 5 columns, each cut to the z cells the sphere reaches), found with one column lookup
// and two binary searches each, without visiting a single point. That is what lets the
// neighbour graph sample K candidates in O(K) instead of scanning thousands.
//
// shaders/crf_graph.comp mirrors candidateRanges and sampleIndex exactly (same float
// operations, `precise` there, no fused multiply-add here), so both find the same candidates.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <unordered_map>
#include <utility>
#include <vector>

namespace semap::gpu::crf {

// Cells per radius: a sphere then touches at most 5 cells along each axis. Finer cells fit
// the sphere better (fewer candidates outside the radius) but cost more lookups; at 2 about
// 60 % of a surface's candidates lie within the radius.
inline constexpr int kCellsPerRadius = 2;
inline constexpr int kCellReach = kCellsPerRadius;  // cells searched either side of a point's
inline constexpr int kMaxCandidateRanges = (2 * kCellReach + 1) * (2 * kCellReach + 1);

struct CellGrid {
  float radius = 0;                     // map units
  float cell = 0;                       // edge length: radius / kCellsPerRadius
  std::vector<Eigen::Array3i> cell_of;  // per point
  std::vector<uint32_t> order;          // points sorted by cell (x, y, z), then index
  // Non-empty cells in sorted order: z coordinate and first position in `order`;
  // cell_begin has one more entry (the point count), so cell k ends at cell_begin[k + 1].
  std::vector<int32_t> cell_z;
  std::vector<uint32_t> cell_begin;
  // Column (x, y) -> its cells [first, end) in cell_z / cell_begin.
  std::unordered_map<uint64_t, std::pair<uint32_t, uint32_t>> columns;

  // The two words of a column's key, each coordinate offset by 2^20 (cells within +-2^20).
  static std::array<uint32_t, 2> columnWords(int x, int y);
  static uint64_t columnKey(int x, int y);
};

CellGrid buildCellGrid(const std::vector<Eigen::Vector3f>& position, double radius);

// A point's candidates: consecutive ranges of grid.order in a fixed order (columns x then y
// ascending), `total` points in all, the point itself among them.
struct CandidateRanges {
  int count = 0;
  uint32_t total = 0;
  std::array<uint32_t, kMaxCandidateRanges> begin{}, end{};
};
CandidateRanges candidateRanges(const CellGrid& grid, const Eigen::Vector3f& point,
                                const Eigen::Array3i& cell);

// The t-th of `samples` candidates spread evenly over `total` (sample t stands for the
// candidates around position floor((t + 1/2) total / samples)), in 32-bit integers as on the
// GPU: samples <= 1024.
inline uint32_t sampleIndex(uint32_t t, uint32_t total, uint32_t samples) {
  const uint32_t twice = 2 * samples, whole = total / twice, rest = total % twice;
  return (2 * t + 1) * whole + ((2 * t + 1) * rest) / twice;
}

// Largest max_neighbors that sampleIndex's 32-bit arithmetic allows.
inline constexpr int kMaxSampledNeighbors = 1024;

}  // namespace semap::gpu::crf
