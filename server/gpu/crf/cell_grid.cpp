#include "gpu/crf/cell_grid.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace semap::gpu::crf {
namespace {

constexpr int kCoordinateOffset = 1 << 20;

// Distance along one axis from coordinate p to the cell `c` (0 inside it), as the shader
// computes it.
float axisGap(float p, int c, int own, float cell) {
  if (c < own) return p - static_cast<float>(c + 1) * cell;
  if (c > own) return static_cast<float>(c) * cell - p;
  return 0.0f;
}

}  // namespace

std::array<uint32_t, 2> CellGrid::columnWords(int x, int y) {
  return {static_cast<uint32_t>(x + kCoordinateOffset),
          static_cast<uint32_t>(y + kCoordinateOffset)};
}

uint64_t CellGrid::columnKey(int x, int y) {
  const auto w = columnWords(x, y);
  return (uint64_t{w[0]} << 32) | w[1];
}

CellGrid buildCellGrid(const std::vector<Eigen::Vector3f>& position, double radius) {
  if (!(radius > 0)) throw std::invalid_argument("crf cell grid: radius must be positive");
  CellGrid g;
  g.radius = static_cast<float>(radius);
  g.cell = static_cast<float>(radius / kCellsPerRadius);
  const size_t n = position.size();
  g.cell_of.resize(n);
  for (size_t i = 0; i < n; ++i) {
    const Eigen::Vector3f& p = position[i];
    if (!p.allFinite()) throw std::invalid_argument("crf cell grid: a position is not finite");
    const Eigen::Array3f c = (p.array() / g.cell).floor();
    if ((c.abs() >= static_cast<float>(kCoordinateOffset - 2 * kCellReach)).any())
      throw std::invalid_argument(
          "crf cell grid: the map spans more than 2^20 cells; the CRF radius is too small for "
          "its extent");
    g.cell_of[i] = c.cast<int>();
  }
  // One sort of (cell key, index): 21 bits per axis, x most significant.
  std::vector<std::pair<uint64_t, uint32_t>> keyed(n);
  for (size_t i = 0; i < n; ++i) {
    const Eigen::Array3i& c = g.cell_of[i];
    keyed[i] = {(uint64_t(c.x() + kCoordinateOffset) << 42) |
                    (uint64_t(c.y() + kCoordinateOffset) << 21) |
                    uint64_t(c.z() + kCoordinateOffset),
                static_cast<uint32_t>(i)};
  }
  std::sort(keyed.begin(), keyed.end());
  g.order.resize(n);
  for (size_t i = 0; i < n; ++i) g.order[i] = keyed[i].second;
  for (size_t e = 0; e < n;) {
    const Eigen::Array3i column = g.cell_of[g.order[e]];
    const auto first_cell = static_cast<uint32_t>(g.cell_z.size());
    while (e < n && g.cell_of[g.order[e]].x() == column.x() &&
           g.cell_of[g.order[e]].y() == column.y()) {
      const int z = g.cell_of[g.order[e]].z();
      g.cell_z.push_back(z);
      g.cell_begin.push_back(static_cast<uint32_t>(e));
      while (e < n && g.cell_of[g.order[e]].x() == column.x() &&
             g.cell_of[g.order[e]].y() == column.y() && g.cell_of[g.order[e]].z() == z)
        ++e;
    }
    g.columns[CellGrid::columnKey(column.x(), column.y())] = {
        first_cell, static_cast<uint32_t>(g.cell_z.size())};
  }
  g.cell_begin.push_back(static_cast<uint32_t>(n));
  return g;
}

CandidateRanges candidateRanges(const CellGrid& g, const Eigen::Vector3f& p,
                                const Eigen::Array3i& c) {
  CandidateRanges r;
  const float r2 = g.radius * g.radius;
  for (int dx = -kCellReach; dx <= kCellReach; ++dx) {
    const float gx = axisGap(p.x(), c.x() + dx, c.x(), g.cell);
    for (int dy = -kCellReach; dy <= kCellReach; ++dy) {
      const float gy = axisGap(p.y(), c.y() + dy, c.y(), g.cell);
      const float gxy = gx * gx + gy * gy;
      if (gxy > r2) continue;
      // The z cells of this column that the sphere reaches: contiguous, around c.z().
      int z_low = c.z(), z_high = c.z();
      for (int dz = 1; dz <= kCellReach; ++dz) {
        const float gz = axisGap(p.z(), c.z() - dz, c.z(), g.cell);
        if (gxy + gz * gz <= r2) z_low = c.z() - dz;
      }
      for (int dz = 1; dz <= kCellReach; ++dz) {
        const float gz = axisGap(p.z(), c.z() + dz, c.z(), g.cell);
        if (gxy + gz * gz <= r2) z_high = c.z() + dz;
      }
      const auto column = g.columns.find(CellGrid::columnKey(c.x() + dx, c.y() + dy));
      if (column == g.columns.end()) continue;
      const auto first = g.cell_z.begin() + column->second.first;
      const auto last = g.cell_z.begin() + column->second.second;
      const auto lo = std::lower_bound(first, last, z_low) - g.cell_z.begin();
      const auto hi = std::upper_bound(first, last, z_high) - g.cell_z.begin();
      if (lo == hi) continue;
      r.begin[r.count] = g.cell_begin[lo];
      r.end[r.count] = g.cell_begin[hi];
      r.total += r.end[r.count] - r.begin[r.count];
      ++r.count;
    }
  }
  return r;
}

}  // namespace semap::gpu::crf
