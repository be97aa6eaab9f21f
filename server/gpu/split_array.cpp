#include "gpu/split_array.h"

#include <algorithm>
#include <limits>
#include <stdexcept>

#include "gpu/context.h"

namespace semap::gpu {

size_t SplitLayout::chunks() const {
  if (count == 0) return 0;
  return static_cast<size_t>((count + chunk_elements - 1) / chunk_elements);
}

uint64_t SplitLayout::chunkCount(size_t chunk) const {
  const uint64_t begin = chunkBegin(chunk);
  return begin >= count ? 0 : std::min(chunk_elements, count - begin);
}

SplitLayout planSplit(uint64_t count, uint32_t element_bytes, const DeviceInfo& device,
                      uint64_t max_chunk_bytes) {
  if (element_bytes == 0) throw std::invalid_argument("split array: element size 0");
  uint64_t limit = device.max_storage_buffer_range;
  if (device.max_memory_allocation_size != 0)
    limit = std::min(limit, device.max_memory_allocation_size);
  if (max_chunk_bytes != 0) limit = std::min(limit, max_chunk_bytes);
  uint64_t elements = limit / element_bytes;
  elements = std::min<uint64_t>(elements, std::numeric_limits<uint32_t>::max());
  elements -= elements % kSplitGranularity;
  if (elements == 0)
    throw std::invalid_argument("split array: a chunk limit of " + std::to_string(limit) +
                                " bytes cannot hold " + std::to_string(kSplitGranularity) +
                                " elements of " + std::to_string(element_bytes) + " bytes");
  SplitLayout layout;
  layout.count = count;
  layout.element_bytes = element_bytes;
  layout.chunk_elements = elements;
  return layout;
}

SplitArray::SplitArray(Context& context, uint64_t count, uint32_t element_bytes, std::string name,
                       uint64_t max_chunk_bytes)
    : layout_(planSplit(count, element_bytes, context.info(), max_chunk_bytes)),
      name_(std::move(name)) {
  const size_t n = layout_.chunks();
  chunks_.reserve(n);
  for (size_t i = 0; i < n; ++i)
    chunks_.emplace_back(context, layout_.chunkCount(i) * element_bytes, MemoryUsage::Device,
                         name_ + "[" + std::to_string(i) + "]");
}

void SplitArray::checkBytes(size_t bytes, const char* what) const {
  if (bytes != layout_.count * layout_.element_bytes)
    throw std::invalid_argument(std::string(what) + " of split array '" + name_ +
                                "': " + std::to_string(bytes) + " bytes for an array of " +
                                std::to_string(layout_.count * layout_.element_bytes));
}

void SplitArray::upload(std::span<const std::byte> bytes) {
  checkBytes(bytes.size(), "upload");
  for (size_t i = 0; i < chunks_.size(); ++i)
    chunks_[i].upload(bytes.subspan(chunkBegin(i) * layout_.element_bytes, chunks_[i].size()));
}

void SplitArray::download(std::span<std::byte> bytes) const {
  checkBytes(bytes.size(), "download");
  for (size_t i = 0; i < chunks_.size(); ++i)
    chunks_[i].download(bytes.subspan(chunkBegin(i) * layout_.element_bytes, chunks_[i].size()));
}

}  // namespace semap::gpu
