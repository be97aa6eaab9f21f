// What the tile-based kernels (scan, reduce) share: the element types, the tile geometry
// chosen from the device's limits, the push-constant block, the per-level element counts of
// a recursive pass, and grow-only workspace buffers.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "gpu/buffer.h"
#include "gpu/recorder.h"

namespace semap::gpu {

class Context;
class Pipeline;
struct DeviceInfo;

enum class ElementType { U32, F32 };

// "u32" / "f32": the suffix of the shader variants (shaders/CMakeLists.txt).
const char* shaderSuffix(ElementType type);

// A tile is workgroup_size x items_per_thread consecutive elements, handled by one workgroup.
struct TileShape {
  uint32_t workgroup_size = 256;  // power of two
  uint32_t items_per_thread = 8;
  uint32_t tile() const { return workgroup_size * items_per_thread; }
};

// Which implementation a tile kernel uses. Subgroup kernels need subgroup arithmetic in
// compute shaders (DeviceInfo::subgroup_arithmetic) and need far fewer barriers; the shared
// memory kernels run anywhere. Both give identical integer results.
enum class KernelVariant { Auto, Subgroup, SharedMemory };

// Resolves Auto from the device; throws std::invalid_argument if Subgroup is asked of a
// device without subgroup arithmetic.
KernelVariant resolveVariant(KernelVariant requested, const DeviceInfo& device);

// The largest shape up to 256 x `items_per_thread` that the device allows, given the shared
// memory a kernel needs per tile element and per thread (in 32-bit words). 256 threads keep
// every GPU we know busy per workgroup; several items per thread amortise the
// workgroup-level pass.
TileShape chooseTileShape(const DeviceInfo& device, uint32_t items_per_thread,
                          double shared_words_per_item, double shared_words_per_thread);

// The push constants of every tile kernel; matches `Push` in shaders/scan_tiles.comp,
// scan_add.comp and reduce_tiles.comp.
struct TilePush {
  uint32_t count;      // elements in the bound buffer
  uint32_t tile_base;  // index of the buffer's first tile in the per-tile output
  uint32_t num_tiles;  // tiles in the bound buffer
};

// Element counts of a recursive tile pass: [n, ceil(n/tile), ..., 1], at least one pass
// (n = 1 gives [1, 1]); n = 0 gives [0].
std::vector<uint64_t> levelCounts(uint64_t n, uint32_t tile);

// Records one tile kernel over `count` elements of `data` (binding 0) with `per_tile`
// (binding 1), whose tile outputs start at `tile_base`.
void dispatchTiles(Recorder& recorder, const Pipeline& pipeline, const TileShape& shape,
                   Binding data, Binding per_tile, uint64_t count, uint64_t tile_base);

// Device buffers for the levels of a recursive pass, kept between calls and only grown. A
// buffer that is outgrown is retired, not freed, since a pending recording may still use it.
class LevelWorkspace {
 public:
  LevelWorkspace(Context& context, std::string name) : context_(context), name_(std::move(name)) {}
  // The buffer for `level` (1-based), at least `bytes` long.
  const Buffer& get(size_t level, uint64_t bytes);

 private:
  Context& context_;
  std::string name_;
  std::vector<std::unique_ptr<Buffer>> levels_;  // stable addresses while levels are added
  std::vector<std::unique_ptr<Buffer>> retired_;
};

}  // namespace semap::gpu
