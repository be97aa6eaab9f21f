#include "gpu/pipeline_cache.h"

#include <unistd.h>

#include <cstdio>
#include <cstring>
#include <fstream>
#include <iterator>
#include <string>
#include <system_error>
#include <vector>

#include "gpu/vk_check.h"

namespace semap::gpu {
namespace {

namespace fs = std::filesystem;

// The header every driver writes first (the Vulkan specification, "Pipeline Cache").
struct CacheHeader {
  uint32_t bytes;
  uint32_t version;
  uint32_t vendor_id;
  uint32_t device_id;
  uint8_t uuid[VK_UUID_SIZE];
};

bool isThisDevicesData(const std::vector<char>& data, const VkPhysicalDeviceProperties& device) {
  CacheHeader header{};
  if (data.size() < sizeof header) return false;
  std::memcpy(&header, data.data(), sizeof header);
  return header.bytes >= sizeof header && header.bytes <= data.size() &&
         header.version == VK_PIPELINE_CACHE_HEADER_VERSION_ONE &&
         header.vendor_id == device.vendorID && header.device_id == device.deviceID &&
         std::memcmp(header.uuid, device.pipelineCacheUUID, VK_UUID_SIZE) == 0;
}

std::string hex(const uint8_t* bytes, size_t count) {
  std::string out;
  char digits[3];
  for (size_t i = 0; i < count; ++i) {
    std::snprintf(digits, sizeof digits, "%02x", bytes[i]);
    out += digits;
  }
  return out;
}

std::vector<char> readAll(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) return {};
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

}  // namespace

PipelineCache::PipelineCache(VkPhysicalDevice physical_device, VkDevice device,
                             const fs::path& directory)
    : device_(device) {
  VkPhysicalDeviceProperties properties{};
  vkGetPhysicalDeviceProperties(physical_device, &properties);
  std::vector<char> data;
  if (!directory.empty()) {
    char ids[32];
    std::snprintf(ids, sizeof ids, "%04x-%04x-", properties.vendorID, properties.deviceID);
    file_ = directory / ("vulkan-pipelines-" + std::string(ids) +
                         hex(properties.pipelineCacheUUID, VK_UUID_SIZE) + ".bin");
    data = readAll(file_);
    if (!isThisDevicesData(data, properties)) data.clear();
  }
  VkPipelineCacheCreateInfo info{VK_STRUCTURE_TYPE_PIPELINE_CACHE_CREATE_INFO};
  info.initialDataSize = data.size();
  info.pInitialData = data.empty() ? nullptr : data.data();
  check(vkCreatePipelineCache(device_, &info, nullptr, &cache_), "vkCreatePipelineCache");
  loaded_bytes_ = saved_bytes_ = data.size();
}

PipelineCache::~PipelineCache() {
  save();
  vkDestroyPipelineCache(device_, cache_, nullptr);
}

bool PipelineCache::save() {
  if (file_.empty()) return true;
  size_t bytes = 0;
  if (vkGetPipelineCacheData(device_, cache_, &bytes, nullptr) != VK_SUCCESS) return false;
  if (bytes == saved_bytes_) return true;  // nothing compiled since it was read or saved
  std::vector<char> data(bytes);
  if (vkGetPipelineCacheData(device_, cache_, &bytes, data.data()) != VK_SUCCESS) return false;
  data.resize(bytes);
  // Processes on the same device may save at once: each writes a name of its own and renames
  // it over the file, so the file is always one process's whole data.
  std::error_code error;
  fs::create_directories(file_.parent_path(), error);
  const fs::path partial = file_.string() + "." + std::to_string(::getpid()) + ".partial";
  {
    std::ofstream out(partial, std::ios::binary);
    out.write(data.data(), static_cast<std::streamsize>(data.size()));
    if (!out.flush()) {
      fs::remove(partial, error);
      return false;
    }
  }
  fs::rename(partial, file_, error);
  if (error) {
    fs::remove(partial, error);
    return false;
  }
  saved_bytes_ = bytes;
  return true;
}

}  // namespace semap::gpu
