#include "gpu/ops/tiled.h"

#include <algorithm>
#include <bit>
#include <stdexcept>

#include "gpu/context.h"
#include "gpu/pipeline.h"

namespace semap::gpu {

const char* shaderSuffix(ElementType type) { return type == ElementType::U32 ? "u32" : "f32"; }

KernelVariant resolveVariant(KernelVariant requested, const DeviceInfo& device) {
  if (requested == KernelVariant::Auto)
    return device.subgroup_arithmetic ? KernelVariant::Subgroup : KernelVariant::SharedMemory;
  if (requested == KernelVariant::Subgroup && !device.subgroup_arithmetic)
    throw std::invalid_argument("device '" + device.name +
                                "' has no subgroup arithmetic in compute shaders");
  return requested;
}

TileShape chooseTileShape(const DeviceInfo& device, uint32_t items_per_thread,
                          double shared_words_per_item, double shared_words_per_thread) {
  TileShape shape;
  shape.items_per_thread = items_per_thread;
  const uint32_t max_threads =
      std::min(device.max_workgroup_invocations, device.max_workgroup_size[0]);
  shape.workgroup_size = std::bit_floor(std::min<uint32_t>(shape.workgroup_size, max_threads));
  auto shared_bytes = [&](const TileShape& s) {
    return 4.0 * (shared_words_per_item * s.tile() + shared_words_per_thread * s.workgroup_size);
  };
  while (shape.items_per_thread > 1 && shared_bytes(shape) > device.max_compute_shared_memory)
    shape.items_per_thread /= 2;
  while (shape.workgroup_size > 1 && shared_bytes(shape) > device.max_compute_shared_memory)
    shape.workgroup_size /= 2;
  if (shape.workgroup_size == 0 || shared_bytes(shape) > device.max_compute_shared_memory)
    throw std::runtime_error("device '" + device.name +
                             "' has too little shared memory for tile kernels");
  return shape;
}

std::vector<uint64_t> levelCounts(uint64_t n, uint32_t tile) {
  std::vector<uint64_t> counts{n};
  if (n == 0) return counts;
  do counts.push_back((counts.back() + tile - 1) / tile);
  while (counts.back() > 1);
  return counts;
}

void dispatchTiles(Recorder& recorder, const Pipeline& pipeline, const TileShape& shape,
                   Binding data, Binding per_tile, uint64_t count, uint64_t tile_base) {
  const uint64_t tiles = (count + shape.tile() - 1) / shape.tile();
  const TilePush push{static_cast<uint32_t>(count), static_cast<uint32_t>(tile_base),
                      static_cast<uint32_t>(tiles)};
  // Grid::linear needs the device limits; the pipeline's context has them.
  recorder.dispatch(pipeline, {data, per_tile}, push, Grid::linear(tiles, recorder.device()));
}

const Buffer& LevelWorkspace::get(size_t level, uint64_t bytes) {
  if (levels_.size() < level) levels_.resize(level);
  std::unique_ptr<Buffer>& slot = levels_[level - 1];
  if (!slot || slot->size() < bytes) {
    if (slot) retired_.push_back(std::move(slot));
    slot = std::make_unique<Buffer>(context_, std::max<uint64_t>(bytes, 16), MemoryUsage::Device,
                                    name_ + ".level" + std::to_string(level));
  }
  return *slot;
}

}  // namespace semap::gpu
