// The device's compiled pipelines kept on disk, so that a process pays the driver's shader
// compilation once per device and semap build, not at every start. One file per device
// (vendor, device and the driver's cache UUID in its name) in the cache directory
// (core/paths.h: cacheDir); data the driver did not write for this device is not given back
// to it. Saving is best effort: a cache that cannot be written costs only time.
#pragma once

#include <vulkan/vulkan.h>

#include <cstddef>
#include <filesystem>

namespace semap::gpu {

class PipelineCache {
 public:
  // `directory` empty: no file, an in-memory cache only.
  PipelineCache(VkPhysicalDevice physical_device, VkDevice device,
                const std::filesystem::path& directory);
  ~PipelineCache();  // saves when the driver's data changed, then destroys the cache
  PipelineCache(const PipelineCache&) = delete;
  PipelineCache& operator=(const PipelineCache&) = delete;

  VkPipelineCache handle() const { return cache_; }
  const std::filesystem::path& file() const { return file_; }
  // Bytes read from the file and handed to the driver (0: none, or not this device's).
  size_t loadedBytes() const { return loaded_bytes_; }

  // Writes the driver's data to the file now (the destructor does it too); false when it
  // could not be written.
  bool save();

 private:
  VkDevice device_;
  VkPipelineCache cache_ = VK_NULL_HANDLE;
  std::filesystem::path file_;
  size_t loaded_bytes_ = 0;
  size_t saved_bytes_ = 0;
};

}  // namespace semap::gpu
