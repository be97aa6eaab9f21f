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
    std::sort(keyed.begin(), keyed.end());
    return keyed;
  }
  const auto ey = static_cast<size_t>(extent.y()), ez = static_cast<size_t>(extent.z());
  auto dense = [&](const Eigen::Array3i& c) {
    return (static_cast<size_t>(c.x() - low.x()) * ey + static_cast<size_t>(c.y() - low.y())) * ez +
           static_cast<size_t>(c.z() - low.z());
  };
  std::vector<uint32_t> next(static_cast<size_t>(extent.prod()) + 1, 0);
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
  // (cell key, index) pairs in order: 21 bits per axis, x most significant.
  auto key = [](int x, int y, int z) {
    return (uint64_t(x + kCoordinateOffset) << 42) | (uint64_t(y + kCoordinateOffset) << 21) |
           uint64_t(z + kCoordinateOffset);
  };
  const std::vector<std::pair<uint64_t, uint32_t>> keyed = sortedByCell(g.cell_of, key);
  g.order.resize(n);
  for (size_t i = 0; i < n; ++i) g.order[i] = keyed[i].second;

  // The non-empty cells in sorted order (their keys and where they begin in `order`), then
  // the table: every cell's bounds are lower bounds among those keys.
  std::vector<uint64_t> cell_key;
  std::vector<uint32_t> cell_begin;
  g.cell_index.resize(n);
  for (size_t e = 0; e < n; ++e) {
    if (e == 0 || keyed[e].first != keyed[e - 1].first) {
      cell_key.push_back(keyed[e].first);
      cell_begin.push_back(static_cast<uint32_t>(e));
    }
    g.cell_index[keyed[e].second] = static_cast<uint32_t>(cell_key.size() - 1);
  }
  const size_t cells = cell_key.size();
  g.bounds.assign(cells * kBoundsPerCell, 0);
  for (size_t k = 0; k < cells; ++k) {
    const Eigen::Array3i c = g.cell_of[g.order[cell_begin[k]]];
    uint32_t* out = &g.bounds[k * kBoundsPerCell];
    for (int dx = -kCellReach; dx <= kCellReach; ++dx)
      for (int dy = -kCellReach; dy <= kCellReach; ++dy, out += kZBounds) {
        // The column's cells, then the first one at or above each z.
        const auto first = std::lower_bound(cell_key.begin(), cell_key.end(),
                                            key(c.x() + dx, c.y() + dy, -kCoordinateOffset));
        const auto last = std::lower_bound(first, cell_key.end(),
                                           key(c.x() + dx, c.y() + dy + 1, -kCoordinateOffset));
        if (first == last) continue;  // no points: every bound 0, every range empty
        for (int t = 0; t < kZBounds; ++t) {
          const auto at =
              std::lower_bound(first, last, key(c.x() + dx, c.y() + dy, c.z() - kCellReach + t));
          out[t] =
              at == cell_key.end() ? static_cast<uint32_t>(n) : cell_begin[at - cell_key.begin()];
        }
      }
  }
  return g;
}

CandidateRanges candidateRanges(const CellGrid& g, const Eigen::Vector3f& p, size_t i) {
  CandidateRanges r;
  const Eigen::Array3i& c = g.cell_of[i];
  const uint32_t* bound = &g.bounds[size_t{g.cell_index[i]} * kBoundsPerCell];
  const float r2 = g.radius * g.radius;
  for (int dx = -kCellReach; dx <= kCellReach; ++dx) {
    const float gx = axisGap(p.x(), c.x() + dx, c.x(), g.cell);
    for (int dy = -kCellReach; dy <= kCellReach; ++dy, bound += kZBounds) {
      const float gy = axisGap(p.y(), c.y() + dy, c.y(), g.cell);
      const float gxy = gx * gx + gy * gy;
      if (gxy > r2) continue;
      // The z cells of this column that the sphere reaches: contiguous, around c.z().
      int low = kCellReach, high = kCellReach;  // as offsets t of bound[t]
      for (int dz = 1; dz <= kCellReach; ++dz) {
        const float gz = axisGap(p.z(), c.z() - dz, c.z(), g.cell);
        if (gxy + gz * gz <= r2) low = kCellReach - dz;
      }
      for (int dz = 1; dz <= kCellReach; ++dz) {
        const float gz = axisGap(p.z(), c.z() + dz, c.z(), g.cell);
        if (gxy + gz * gz <= r2) high = kCellReach + dz;
      }
      const uint32_t begin = bound[low], end = bound[high + 1];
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
