// Reduction (sum, min or max) of a SplitArray of uint32 or float on the GPU: each tile is
// reduced to one value, then the partial results are reduced the same way until one is left.
// With subgroup arithmetic the tile pass is reduce_subgroup.comp (one barrier), else
// reduce_tiles.comp (a shared-memory tree).
// Unsigned sums wrap modulo 2^32; float sums are in tree order (not the order of a CPU loop).
#pragma once

#include <memory>

#include "gpu/ops/tiled.h"
#include "gpu/pipeline.h"

namespace semap::gpu {

class Context;
class Recorder;
class SplitArray;

class ReduceOp {
 public:
  enum class Kind : uint32_t { Sum = 0, Min = 1, Max = 2 };  // = OP in reduce_tiles.comp

  ReduceOp(Context& context, ElementType type, Kind kind,
           KernelVariant variant = KernelVariant::Auto);

  // Records the reduction of all of `data` into the 4 bytes of `result` at `result_offset`.
  // An empty array gives the identity (0 for sums and max of uint32, +inf for float min, ...).
  void record(Recorder& recorder, const SplitArray& data, const Buffer& result,
              VkDeviceSize result_offset = 0);

  const TileShape& shape() const { return shape_; }
  KernelVariant variant() const { return variant_; }

 private:
  ElementType type_;
  Kind kind_;
  KernelVariant variant_;
  TileShape shape_;
  std::unique_ptr<Pipeline> tiles_;
  LevelWorkspace workspace_;
};

// The identity of `kind` for `type`, as the 32-bit pattern the kernel uses.
uint32_t reduceIdentityBits(ElementType type, ReduceOp::Kind kind);

}  // namespace semap::gpu
