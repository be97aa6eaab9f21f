#include "gpu/ops/reduce.h"

#include <bit>
#include <limits>
#include <stdexcept>

#include "gpu/context.h"
#include "gpu/recorder.h"
#include "gpu/split_array.h"
#include "shaders/reduce_subgroup_f32.h"
#include "shaders/reduce_subgroup_u32.h"
#include "shaders/reduce_tiles_f32.h"
#include "shaders/reduce_tiles_u32.h"

namespace semap::gpu {
namespace {

// reduce_tiles.comp keeps one value per thread in shared memory (8 items per thread);
// reduce_subgroup.comp one per subgroup of at least 4 lanes (32 items per thread: 1.3x
// faster than 8 on lavapipe).
TileShape shapeFor(KernelVariant variant, const DeviceInfo& device) {
  return variant == KernelVariant::Subgroup ? chooseTileShape(device, 32, 0.0, 0.25)
                                            : chooseTileShape(device, 8, 0.0, 1.0);
}

std::span<const uint32_t> tileShader(ElementType type, KernelVariant variant) {
  const bool u32 = type == ElementType::U32;
  if (variant == KernelVariant::Subgroup)
    return u32 ? std::span<const uint32_t>(reduce_subgroup_u32)
               : std::span<const uint32_t>(reduce_subgroup_f32);
  return u32 ? std::span<const uint32_t>(reduce_tiles_u32)
             : std::span<const uint32_t>(reduce_tiles_f32);
}

}  // namespace

uint32_t reduceIdentityBits(ElementType type, ReduceOp::Kind kind) {
  if (kind == ReduceOp::Kind::Sum) return 0;
  if (type == ElementType::U32) return kind == ReduceOp::Kind::Min ? 0xffffffffu : 0u;
  const float inf = std::numeric_limits<float>::infinity();
  return std::bit_cast<uint32_t>(kind == ReduceOp::Kind::Min ? inf : -inf);
}

ReduceOp::ReduceOp(Context& context, ElementType type, Kind kind, KernelVariant variant)
    : type_(type),
      kind_(kind),
      variant_(resolveVariant(variant, context.info())),
      shape_(shapeFor(variant_, context.info())),
      workspace_(context, std::string("reduce_") + shaderSuffix(type)) {
  const std::string name =
      (variant_ == KernelVariant::Subgroup ? "reduce_subgroup_" : "reduce_tiles_") +
      std::string(shaderSuffix(type));
  tiles_ = std::make_unique<Pipeline>(
      context,
      PipelineDesc{name,
                   tileShader(type, variant_),
                   2,
                   sizeof(TilePush),
                   {shape_.workgroup_size, shape_.items_per_thread, static_cast<uint32_t>(kind)}});
}

void ReduceOp::record(Recorder& recorder, const SplitArray& data, const Buffer& result,
                      VkDeviceSize result_offset) {
  const uint32_t tile = shape_.tile();
  if (data.layout().element_bytes != 4)
    throw std::invalid_argument("reduce: elements must be 4 bytes (uint32 or float)");
  if (kSplitGranularity % tile != 0) throw std::logic_error("reduce: tile does not divide chunks");
  if (data.size() == 0) {
    recorder.fill(result, reduceIdentityBits(type_, kind_), result_offset, 4);
    return;
  }
  const std::vector<uint64_t> counts = levelCounts(data.size(), tile);
  const size_t top = counts.size() - 1;  // level holding the result (count 1)
  std::vector<const Buffer*> level(counts.size(), nullptr);
  for (size_t k = 1; k <= top; ++k) level[k] = &workspace_.get(k, counts[k] * 4);

  for (size_t c = 0; c < data.chunks(); ++c)
    dispatchTiles(recorder, *tiles_, shape_, read(data.chunk(c)), write(*level[1]),
                  data.chunkCount(c), data.chunkBegin(c) / tile);
  for (size_t k = 1; k < top; ++k)
    dispatchTiles(recorder, *tiles_, shape_, read(*level[k]), write(*level[k + 1]), counts[k], 0);
  recorder.copy(*level[top], 0, result, result_offset, 4);
}

}  // namespace semap::gpu
