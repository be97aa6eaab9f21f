// The changed region of a regional CRF run (map/crf_region.h) found on the device from the
// map's world positions, so that a periodic run reads nothing back but two counts
// (shaders/crf_region.comp): the new points' cells deduplicated by a sort, dilated into the
// 5 x 5 x 5 cells around each with their rings, sorted again, and every candidate's cell
// looked up by binary search. The same region as changedRegion (both compute cells in float).
#pragma once

#include <cstdint>
#include <memory>
#include <span>

#include "gpu/buffer.h"
#include "gpu/ops/scan.h"
#include "gpu/ops/sort.h"
#include "gpu/pipeline.h"

namespace semap::gpu {
class Context;
}

namespace semap::map {

// A CRF run's points on the device: map indices ascending, and 1 where the run replaces the
// point's CRF label.
struct DeviceRegion {
  gpu::Buffer members, replace;
  uint32_t points = 0;
};

// One block of the map's world positions (vec4, w = 0 without a pose).
struct WorldBlock {
  const gpu::Buffer* world_position = nullptr;
  uint64_t first = 0;  // its first map index
  uint32_t count = 0;
};

class CrfRegionFinder {
 public:
  explicit CrfRegionFinder(gpu::Context& context);
  ~CrfRegionFinder();

  // The region among `candidates` (map indices ascending, each with a world position) whose
  // new points are those from `first_new` on; `reach` > 0 in map units. Throws
  // std::invalid_argument as changedRegion does.
  DeviceRegion find(std::span<const uint32_t> candidates, uint64_t first_new, double reach,
                    std::span<const WorldBlock> blocks);

  // A region the host chose (a whole-map run), uploaded.
  static DeviceRegion upload(gpu::Context& context, std::span<const uint32_t> members,
                             const std::vector<bool>& replace);

 private:
  gpu::Context& context_;
  gpu::SortOp sort_;
  gpu::ScanOp scan_;
  std::unique_ptr<gpu::Pipeline> passes_[6];  // shaders/crf_region.comp's MODE 0-5
};

}  // namespace semap::map
