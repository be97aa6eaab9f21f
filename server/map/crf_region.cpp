#include "map/crf_region.h"

#include <cmath>
#include <stdexcept>
#include <unordered_set>

namespace semap::map {
namespace {

using Cell = Eigen::Vector3i;

// 21 bits per axis: cells of 2^20 either side of the origin.
constexpr int64_t kAxisBits = 21;
constexpr int64_t kAxisOffset = int64_t{1} << (kAxisBits - 1);

int64_t key(const Cell& c) {
  const auto axis = [](int v) {
    return (int64_t{v} + kAxisOffset) & ((int64_t{1} << kAxisBits) - 1);
  };
  return (axis(c.x()) << (2 * kAxisBits)) | (axis(c.y()) << kAxisBits) | axis(c.z());
}

std::unordered_set<int64_t> dilated(const std::vector<Cell>& cells, int rings) {
  std::unordered_set<int64_t> out;
  for (const Cell& c : cells)
    for (int dx = -rings; dx <= rings; ++dx)
      for (int dy = -rings; dy <= rings; ++dy)
        for (int dz = -rings; dz <= rings; ++dz) out.insert(key(c + Cell(dx, dy, dz)));
  return out;
}

}  // namespace

CrfRegion changedRegion(std::span<const Eigen::Vector4f> world, uint64_t first_new, double reach) {
  if (!(reach > 0) || !std::isfinite(reach))
    throw std::invalid_argument("changed region: the reach must be positive");
  std::vector<Cell> cell_of(world.size());
  std::vector<Cell> new_cells;
  std::unordered_set<int64_t> seen;
  for (size_t i = 0; i < world.size(); ++i) {
    if (world[i].w() == 0.0f) continue;
    // In float, as the device finds the region (map/crf_region_device.h).
    const Eigen::Vector3f cell = (world[i].head<3>() / static_cast<float>(reach)).array().floor();
    if ((cell.array().abs() >= static_cast<float>(kAxisOffset)).any())
      throw std::invalid_argument(
          "changed region: the map spans more than 2^20 cells of the "
          "CRF's reach along an axis");
    cell_of[i] = cell.cast<int>();
    if (i >= first_new && seen.insert(key(cell_of[i])).second) new_cells.push_back(cell_of[i]);
  }
  const std::unordered_set<int64_t> replaced = dilated(new_cells, 1),
                                    context = dilated(new_cells, 2);
  CrfRegion region;
  for (size_t i = 0; i < world.size(); ++i) {
    if (world[i].w() == 0.0f) continue;
    const int64_t k = key(cell_of[i]);
    if (!context.contains(k)) continue;
    region.points.push_back(static_cast<uint32_t>(i));
    region.replace.push_back(replaced.contains(k));
  }
  return region;
}

}  // namespace semap::map
