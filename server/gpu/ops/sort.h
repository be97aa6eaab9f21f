// Sorting on the GPU: 16-byte records (key high word, key low word, value, unused) ascending by
// (key, value), in place, with a bitonic network (shaders/sort_bitonic.comp). Records whose
// value is their index are unique, so the order is the stable sort by key. Bitonic rather
// than radix: one small kernel, no scans, and at the CRF's sizes (up to a few million
// points) its n log^2 n steps are a few milliseconds on a GPU; the stages within a tile of
// 2 x 256 records run in shared memory, one dispatch for the first nine and one per later
// stage.
#pragma once

#include <cstdint>
#include <memory>

#include "gpu/pipeline.h"

namespace semap::gpu {

class Buffer;
class Context;
class Recorder;

// The padding that sortedLength() adds after the records sorts last: every word all ones.
inline constexpr uint32_t kSortPadding = 0xffffffffu;

class SortOp {
 public:
  explicit SortOp(Context& context);
  ~SortOp();

  // Records needed for `count`: the next power of two, at least one tile.
  uint64_t sortedLength(uint64_t count) const;
  // Records the sort of the first `length` (a sortedLength()) records of `records`; the caller
  // fills those past its own with kSortPadding.
  void record(Recorder& recorder, const Buffer& records, uint64_t length) const;

 private:
  Context& context_;
  uint32_t workgroup_size_;
  std::unique_ptr<Pipeline> step_, tile_, tile_steps_;
};

}  // namespace semap::gpu
