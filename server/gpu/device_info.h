// What semap needs to know about a Vulkan device before it uses one: identity, limits and
// optional features, queried once. Kernels size themselves from these numbers; nothing in
// semap hard-codes a subgroup size, a buffer range or atomics support.
#pragma once

#include <vulkan/vulkan.h>

#include <cstdint>
#include <nlohmann/json_fwd.hpp>
#include <string>
#include <string_view>
#include <vector>

namespace semap::gpu {

struct DeviceInfo {
  uint32_t index = 0;  // position in vkEnumeratePhysicalDevices
  VkPhysicalDevice handle = VK_NULL_HANDLE;
  std::string name;         // e.g. "llvmpipe (LLVM 15.0.6, 256 bits)"
  std::string type;         // "discrete", "integrated", "virtual", "cpu", "other"
  std::string driver_name;  // e.g. "llvmpipe" (empty before Vulkan 1.2)
  std::string driver_info;  // e.g. "Mesa 22.3.6 (LLVM 15.0.6)"
  uint32_t api_version = 0;
  uint32_t vendor_id = 0;

  int compute_queue_family = -1;      // a family with compute; -1 = the device cannot compute
  uint32_t timestamp_valid_bits = 0;  // of that family; 0 = no timestamps
  float timestamp_period_ns = 0;      // nanoseconds per timestamp tick

  uint64_t max_storage_buffer_range = 0;  // bytes one storage-buffer binding may cover
  uint64_t max_memory_allocation_size = 0;
  uint64_t min_storage_buffer_offset_alignment = 0;
  uint32_t max_compute_shared_memory = 0;  // bytes per workgroup
  uint32_t max_workgroup_invocations = 0;
  uint32_t max_workgroup_size[3] = {0, 0, 0};
  uint32_t max_workgroup_count[3] = {0, 0, 0};
  uint32_t max_push_constants_size = 0;
  uint32_t subgroup_size = 0;
  bool subgroup_arithmetic = false;  // subgroupAdd & co. in compute shaders
  bool subgroup_ballot = false;
  bool subgroup_shuffle = false;
  bool float_atomic_add = false;      // shaderBufferFloat32AtomicAdd
  bool float_atomic_min_max = false;  // shaderBufferFloat32AtomicMinMax
  uint64_t device_local_bytes = 0;    // largest device-local heap
  bool unified_memory = false;        // a device-local memory type is also host-visible

  bool usable() const { return compute_queue_family >= 0; }
  std::string apiVersionString() const;
};

std::vector<DeviceInfo> queryDevices(VkInstance instance);

// Picks the device semap uses. An empty `selector` prefers, in order, a discrete GPU, an
// integrated one, a virtual one, then a CPU implementation (lavapipe). A selector that is all
// digits picks that index; otherwise it is a case-insensitive substring of the name or driver
// ("llvmpipe", "nvidia"). Throws, listing the devices, if nothing usable matches.
const DeviceInfo& chooseDevice(const std::vector<DeviceInfo>& devices, std::string_view selector);

// The selector from SEMAP_VK_DEVICE, or empty.
std::string deviceSelectorFromEnvironment();

nlohmann::json toJson(const DeviceInfo& info);

}  // namespace semap::gpu
