#include "gpu/crf/cell_grid.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "core/parallel.h"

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

// The points' (cell key, index) sorted: by counting over the box of occupied cells where
// that box holds few cells for the points (a map has hundreds of points per cell), else by
// one sort.
template <typename Key>
std::vector<std::pair<uint64_t, uint32_t>> sortedByCell(const std::vector<Eigen::Array3i>& cell_of,
                                                        const Key& key) {
  const size_t n = cell_of.size();
  std::vector<std::pair<uint64_t, uint32_t>> keyed(n);
  auto keyOf = [&](size_t i) {
    return std::pair{key(cell_of[i].x(), cell_of[i].y(), cell_of[i].z()), static_cast<uint32_t>(i)};
  };
  Eigen::Array3i low = Eigen::Array3i::Zero(), high = Eigen::Array3i::Zero();
  for (size_t i = 0; i < n; ++i) {
    low = i == 0 ? cell_of[i] : low.min(cell_of[i]);
    high = i == 0 ? cell_of[i] : high.max(cell_of[i]);
  }
  const Eigen::Array3d extent = (high - low + 1).cast<double>();
  if (n == 0 || extent.prod() > 4.0 * static_cast<double>(n) + 4096) {
    for (size_t i = 0; i < n; ++i) keyed[i] = keyOf(i);
    parallelSort(keyed);
    return keyed;
  }
  const auto ey = static_cast<size_t>(extent.y()), ez = static_cast<size_t>(extent.z());
  auto dense = [&](const Eigen::Array3i& c) {
    return (static_cast<size_t>(c.x() - low.x()) * ey + static_cast<size_t>(c.y() - low.y())) * ez +
           static_cast<size_t>(c.z() - low.z());
  };
  std::vector<uint32_t> next(static_cast<size_t>(extent.prod()) + 1);
  for (size_t i = 0; i < n; ++i) ++next[dense(cell_of[i]) + 1];
  for (size_t k = 1; k < next.size(); ++k) next[k] += next[k - 1];
  for (size_t i = 0; i < n; ++i) keyed[next[dense(cell_of[i])]++] = keyOf(i);  // index order kept
  return keyed;
}

}  // namespace

CellGrid buildCellGrid(const std::vector<Eigen::Vector3f>& position, double radius) {
  if (!(radius > 0)) throw std::invalid_argument("crf cell grid: radius must be positive");
  CellGrid g;
  g.radius = static_cast<float>(radius);
  g.cell = static_cast<float>(radius / kCellsPerRadius);
  const size_t n = position.size();
  g.cell_of = std::vector<Eigen::Array3i>(n);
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
  // (cell key, index) pairs in order: 21 bits per axis, x most significant.
  auto key = [](int x, int y, int z) {
    return (uint64_t(x + kCoordinateOffset) << 42) | (uint64_t(y + kCoordinateOffset) << 21) |
           uint64_t(z + kCoordinateOffset);
  };
  const std::vector<std::pair<uint64_t, uint32_t>> keyed = sortedByCell(g.cell_of, key);
  g.order = std::vector<uint32_t>(n);
  for (size_t i = 0; i < n; ++i) g.order[i] = keyed[i].second;

  // The non-empty cells in sorted order (their keys and where they begin in `order`).
  std::vector<uint64_t> cell_key;
  std::vector<uint32_t> cell_begin;
  g.cell_index = std::vector<uint32_t>(n);
  for (size_t e = 0; e < n; ++e) {
    if (e == 0 || keyed[e].first != keyed[e - 1].first) {
      cell_key.push_back(keyed[e].first);
      cell_begin.push_back(static_cast<uint32_t>(e));
    }
    g.cell_index[keyed[e].second] = static_cast<uint32_t>(cell_key.size() - 1);
  }
  const size_t cells = cell_key.size();
  auto zOf = [&](size_t k) { return static_cast<int>(cell_key[k] & 0x1fffff) - kCoordinateOffset; };
  // Columns: runs of cells with the same (x, y).
  struct Column {
    uint64_t xy;
    uint32_t first, last;  // its cells
  };
  std::vector<Column> columns;
  for (size_t k = 0; k < cells; ++k) {
    const uint64_t xy = cell_key[k] >> 21;
    if (columns.empty() || columns.back().xy != xy)
      columns.push_back({xy, static_cast<uint32_t>(k), static_cast<uint32_t>(k + 1)});
    else
      columns.back().last = static_cast<uint32_t>(k + 1);
  }
  g.occupied = std::vector<GridCell>(cells + 1);
  for (size_t c = 0; c < columns.size(); ++c)
    for (uint32_t k = columns[c].first; k < columns[c].last; ++k)
      g.occupied[k] = {zOf(k), cell_begin[k], static_cast<uint32_t>(c), 0};
  g.occupied[cells] = {std::numeric_limits<int32_t>::max(), static_cast<uint32_t>(n), kNoCell, 0};
  // A column's cells share their 25 neighbouring columns, found once: columns come in (x, y)
  // order, so the first candidate column of each dx only moves forward. Along the column z
  // rises, so each neighbour's first cell is found by walking forward too.
  g.first_cell = std::vector<uint32_t>(cells * kMaxCandidateRanges);
  std::array<size_t, 2 * kCellReach + 1> from{};  // per dx: no column before it is wanted
  for (const Column& own : columns) {
    const Eigen::Array3i c = g.cell_of[g.order[cell_begin[own.first]]];
    int slot = 0;
    for (int dx = -kCellReach; dx <= kCellReach; ++dx) {
      size_t& at_column = from[size_t(dx + kCellReach)];
      const uint64_t lowest = key(c.x() + dx, c.y() - kCellReach, 0) >> 21;
      while (at_column < columns.size() && columns[at_column].xy < lowest) ++at_column;
      size_t next = at_column;
      for (int dy = -kCellReach; dy <= kCellReach; ++dy, ++slot) {
        const uint64_t xy = key(c.x() + dx, c.y() + dy, 0) >> 21;
        while (next < columns.size() && columns[next].xy < xy) ++next;
        const bool empty = next == columns.size() || columns[next].xy != xy;
        uint32_t at = empty ? 0 : columns[next].first;
        for (uint32_t k = own.first; k < own.last; ++k) {
          if (!empty)
            while (at < columns[next].last && zOf(at) < zOf(k) - kCellReach) ++at;
          g.first_cell[size_t{k} * kMaxCandidateRanges + size_t(slot)] =
              !empty && at < columns[next].last ? at : kNoCell;
        }
      }
    }
  }
  return g;
}

CandidateRanges candidateRanges(const CellGrid& g, const Eigen::Vector3f& p, size_t i) {
  CandidateRanges r;
  const Eigen::Array3i& c = g.cell_of[i];
  const uint32_t* first = &g.first_cell[size_t{g.cell_index[i]} * kMaxCandidateRanges];
  const float r2 = g.radius * g.radius;
  // The gaps to the cells around, along each axis (as the shader computes them per column).
  std::array<float, 2 * kCellReach + 1> gy;
  std::array<float, kCellReach> below, above;  // z gaps to the cells dz = 1 .. reach away
  for (int d = -kCellReach; d <= kCellReach; ++d)
    gy[size_t(d + kCellReach)] = axisGap(p.y(), c.y() + d, c.y(), g.cell);
  for (int dz = 1; dz <= kCellReach; ++dz) {
    below[size_t(dz - 1)] = axisGap(p.z(), c.z() - dz, c.z(), g.cell);
    above[size_t(dz - 1)] = axisGap(p.z(), c.z() + dz, c.z(), g.cell);
  }
  for (int dx = -kCellReach; dx <= kCellReach; ++dx) {
    const float gx = axisGap(p.x(), c.x() + dx, c.x(), g.cell);
    for (int dy = -kCellReach; dy <= kCellReach; ++dy, ++first) {
      const float gxy = gx * gx + gy[size_t(dy + kCellReach)] * gy[size_t(dy + kCellReach)];
      if (gxy > r2 || *first == kNoCell) continue;
      // The z cells of this column that the sphere reaches: contiguous, around c.z().
      int low = 0, high = 0;  // as offsets from c.z()
      for (int dz = 1; dz <= kCellReach; ++dz) {
        if (gxy + below[size_t(dz - 1)] * below[size_t(dz - 1)] <= r2) low = -dz;
        if (gxy + above[size_t(dz - 1)] * above[size_t(dz - 1)] <= r2) high = dz;
      }
      // From the column's first cell at or above z - reach, its cells at or above z + low
      // begin the range and the first above z + high ends it (the column's end if none).
      uint32_t k = *first;
      const uint32_t column = g.occupied[k].column;
      while (g.occupied[k].column == column && g.occupied[k].z < c.z() + low) ++k;
      const uint32_t begin = g.occupied[k].begin;
      while (g.occupied[k].column == column && g.occupied[k].z <= c.z() + high) ++k;
      const uint32_t end = g.occupied[k].begin;
      if (begin == end) continue;
      r.begin[r.count] = begin;
      r.end[r.count] = end;
      r.total += end - begin;
      ++r.count;
    }
  }
  return r;
}

}  // namespace semap::gpu::crf
