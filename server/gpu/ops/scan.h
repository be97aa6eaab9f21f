// Exclusive prefix sum on the GPU over a SplitArray of uint32 or float, in place:
// out[i] = in[0] + ... + in[i-1], out[0] = 0. Unsigned sums wrap modulo 2^32.
//
// Three kernels, as in the classic reduce-then-scan: scan_tiles scans each tile and writes its
// total; the totals are scanned the same way, recursively, until one is left (the grand
// total); scan_add adds each tile's scanned offset back. The tile pass has a subgroup
// variant (scan_tiles_subgroup.comp) and a shared-memory one (scan_tiles.comp). Every chunk of the
// array shares one tile-sum array, so the chunks scan as one sequence. The CSR neighbour graph of
// the CRF is built with it (count, scan, fill).
#pragma once

#include <memory>

#include "gpu/ops/tiled.h"
#include "gpu/pipeline.h"

namespace semap::gpu {

class Context;
class Recorder;
class SplitArray;

class ScanOp {
 public:
  ScanOp(Context& context, ElementType type, KernelVariant variant = KernelVariant::Auto);

  // Records the scan of all of `data`. If `total` is given, the sum of all elements is
  // written to its 4 bytes at `total_offset`. Workspace is kept inside the op; it may be
  // recorded several times into one recording.
  void record(Recorder& recorder, const SplitArray& data, const Buffer* total = nullptr,
              VkDeviceSize total_offset = 0);

  const TileShape& shape() const { return shape_; }
  KernelVariant variant() const { return variant_; }

 private:
  KernelVariant variant_;
  TileShape shape_;
  std::unique_ptr<Pipeline> tiles_;
  std::unique_ptr<Pipeline> add_;
  LevelWorkspace workspace_;
};

}  // namespace semap::gpu
