#include "gpu/ops/scan.h"

#include <stdexcept>

#include "gpu/context.h"
#include "gpu/recorder.h"
#include "gpu/split_array.h"
#include "shaders/scan_add_f32.h"
#include "shaders/scan_add_u32.h"
#include "shaders/scan_tiles_f32.h"
#include "shaders/scan_tiles_subgroup_f32.h"
#include "shaders/scan_tiles_subgroup_u32.h"
#include "shaders/scan_tiles_u32.h"

namespace semap::gpu {
namespace {

// scan_tiles.comp keeps the tile plus one padding word per 32 elements, and one total per
// thread, in shared memory; 8 items per thread.
TileShape sharedMemoryShape(const DeviceInfo& device) {
  return chooseTileShape(device, 8, 1.0 + 1.0 / 32.0, 1.0);
}
// scan_tiles_subgroup.comp keeps one total per (row, subgroup) and one per subgroup, with
// subgroups of at least 4 lanes; 32 items per thread (on lavapipe 8 take 1.2x as long).
TileShape subgroupShape(const DeviceInfo& device) {
  return chooseTileShape(device, 32, 0.25, 0.25);
}

std::span<const uint32_t> tileShader(ElementType type, KernelVariant variant) {
  const bool u32 = type == ElementType::U32;
  if (variant == KernelVariant::Subgroup)
    return u32 ? std::span<const uint32_t>(scan_tiles_subgroup_u32)
               : std::span<const uint32_t>(scan_tiles_subgroup_f32);
  return u32 ? std::span<const uint32_t>(scan_tiles_u32)
             : std::span<const uint32_t>(scan_tiles_f32);
}

}  // namespace

ScanOp::ScanOp(Context& context, ElementType type, KernelVariant variant)
    : variant_(resolveVariant(variant, context.info())),
      shape_(variant_ == KernelVariant::Subgroup ? subgroupShape(context.info())
                                                 : sharedMemoryShape(context.info())),
      workspace_(context, std::string("scan_") + shaderSuffix(type)) {
  const bool u32 = type == ElementType::U32;
  const std::vector<uint32_t> constants{shape_.workgroup_size, shape_.items_per_thread};
  const std::string suffix = shaderSuffix(type);
  const std::string tiles_name =
      (variant_ == KernelVariant::Subgroup ? "scan_tiles_subgroup_" : "scan_tiles_") + suffix;
  tiles_ = std::make_unique<Pipeline>(context, PipelineDesc{tiles_name, tileShader(type, variant_),
                                                            2, sizeof(TilePush), constants});
  add_ = std::make_unique<Pipeline>(context,
                                    PipelineDesc{"scan_add_" + suffix,
                                                 u32 ? std::span<const uint32_t>(scan_add_u32)
                                                     : std::span<const uint32_t>(scan_add_f32),
                                                 2, sizeof(TilePush), constants});
}

void ScanOp::record(Recorder& recorder, const SplitArray& data, const Buffer* total,
                    VkDeviceSize total_offset) {
  const uint32_t tile = shape_.tile();
  if (data.layout().element_bytes != 4)
    throw std::invalid_argument("scan: elements must be 4 bytes (uint32 or float)");
  if (kSplitGranularity % tile != 0) throw std::logic_error("scan: tile does not divide chunks");
  const std::vector<uint64_t> counts = levelCounts(data.size(), tile);
  const size_t top = counts.size() - 1;  // level holding the grand total (count 1)
  if (data.size() == 0) {
    if (total != nullptr) recorder.fill(*total, 0, total_offset, 4);
    return;
  }
  std::vector<const Buffer*> level(counts.size(), nullptr);
  for (size_t k = 1; k <= top; ++k) level[k] = &workspace_.get(k, counts[k] * 4);

  // Up: scan every tile of the data, then of each level of tile totals.
  for (size_t c = 0; c < data.chunks(); ++c)
    dispatchTiles(recorder, *tiles_, shape_, readWrite(data.chunk(c)), write(*level[1]),
                  data.chunkCount(c), data.chunkBegin(c) / tile);
  for (size_t k = 1; k + 1 <= top; ++k)
    dispatchTiles(recorder, *tiles_, shape_, readWrite(*level[k]), write(*level[k + 1]), counts[k],
                  0);
  // Down: level `top` holds the raw total, so offsets flow from level top - 1 to level 0
  // (the data), k = top - 2 ... 0.
  for (size_t k = top - 1; k-- > 0;) {
    if (k > 0) {
      dispatchTiles(recorder, *add_, shape_, readWrite(*level[k]), read(*level[k + 1]), counts[k],
                    0);
      continue;
    }
    for (size_t c = 0; c < data.chunks(); ++c)
      dispatchTiles(recorder, *add_, shape_, readWrite(data.chunk(c)), read(*level[1]),
                    data.chunkCount(c), data.chunkBegin(c) / tile);
  }
  if (total != nullptr) recorder.copy(*level[top], 0, *total, total_offset, 4);
}

}  // namespace semap::gpu
