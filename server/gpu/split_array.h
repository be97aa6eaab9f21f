// A device array too large for one storage-buffer binding, stored as consecutive chunks.
//
// Each chunk fits one binding (maxStorageBufferRange, 128 MiB on lavapipe) and one
// allocation (maxMemoryAllocationSize), holds at most 2^32-1 elements (shaders index with
// uint), and — except the last — holds a multiple of kSplitGranularity elements, so kernels
// that work in tiles of up to that many elements never see a tile straddle two chunks.
// Kernels run once per chunk; element i lives in chunk i / chunkElements() at offset
// i % chunkElements().
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "gpu/buffer.h"

namespace semap::gpu {

class Context;
struct DeviceInfo;

// Largest tile (in elements) a kernel on a SplitArray may use. 16384 divides every chunk of
// a power-of-two binding limit (128 MiB of 4-byte elements is 2048 of them).
inline constexpr uint64_t kSplitGranularity = 16384;

struct SplitLayout {
  uint64_t count = 0;  // elements in all
  uint32_t element_bytes = 0;
  uint64_t chunk_elements = 0;  // elements in every chunk but the last

  size_t chunks() const;
  uint64_t chunkBegin(size_t chunk) const { return chunk * chunk_elements; }
  uint64_t chunkCount(size_t chunk) const;
};

// The layout for `count` elements on `device`. `max_chunk_bytes` lowers the per-chunk limit
// below the device's (0 = device limits only): tests use it to exercise many chunks cheaply.
SplitLayout planSplit(uint64_t count, uint32_t element_bytes, const DeviceInfo& device,
                      uint64_t max_chunk_bytes = 0);

class SplitArray {
 public:
  SplitArray(Context& context, uint64_t count, uint32_t element_bytes, std::string name,
             uint64_t max_chunk_bytes = 0);

  const SplitLayout& layout() const { return layout_; }
  uint64_t size() const { return layout_.count; }
  size_t chunks() const { return chunks_.size(); }
  const Buffer& chunk(size_t i) const { return chunks_.at(i); }
  uint64_t chunkCount(size_t i) const { return layout_.chunkCount(i); }
  uint64_t chunkBegin(size_t i) const { return layout_.chunkBegin(i); }

  // Whole-array transfers; the byte count must equal size() * element bytes.
  void upload(std::span<const std::byte> bytes);
  void download(std::span<std::byte> bytes) const;

  template <typename T>
  void uploadSpan(std::span<const T> values) {
    upload(std::as_bytes(values));
  }
  template <typename T>
  void downloadSpan(std::span<T> values) const {
    download(std::as_writable_bytes(values));
  }

 private:
  void checkBytes(size_t bytes, const char* what) const;

  SplitLayout layout_;
  std::string name_;
  std::vector<Buffer> chunks_;
};

}  // namespace semap::gpu
