#include "gpu/device_info.h"

#include <algorithm>
#include <cctype>
#include <cstdlib>
#include <cstring>
#include <nlohmann/json.hpp>
#include <stdexcept>

#include "gpu/vk_check.h"

namespace semap::gpu {
namespace {

std::string typeName(VkPhysicalDeviceType type) {
  switch (type) {
    case VK_PHYSICAL_DEVICE_TYPE_DISCRETE_GPU:
      return "discrete";
    case VK_PHYSICAL_DEVICE_TYPE_INTEGRATED_GPU:
      return "integrated";
    case VK_PHYSICAL_DEVICE_TYPE_VIRTUAL_GPU:
      return "virtual";
    case VK_PHYSICAL_DEVICE_TYPE_CPU:
      return "cpu";
    default:
      return "other";
  }
}

// Lower rank is preferred when no selector is given.
int typeRank(const std::string& type) {
  static const char* const order[] = {"discrete", "integrated", "virtual", "cpu"};
  for (int i = 0; i < 4; ++i)
    if (type == order[i]) return i;
  return 4;
}

bool hasDeviceExtension(VkPhysicalDevice device, const char* name) {
  uint32_t count = 0;
  check(vkEnumerateDeviceExtensionProperties(device, nullptr, &count, nullptr),
        "vkEnumerateDeviceExtensionProperties");
  std::vector<VkExtensionProperties> extensions(count);
  check(vkEnumerateDeviceExtensionProperties(device, nullptr, &count, extensions.data()),
        "vkEnumerateDeviceExtensionProperties");
  return std::any_of(extensions.begin(), extensions.end(),
                     [&](const auto& e) { return std::strcmp(e.extensionName, name) == 0; });
}

std::string lower(std::string_view text) {
  std::string out(text);
  std::transform(out.begin(), out.end(), out.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return out;
}

DeviceInfo queryDevice(VkPhysicalDevice device, uint32_t index) {
  DeviceInfo info;
  info.index = index;
  info.handle = device;

  VkPhysicalDeviceProperties base{};
  vkGetPhysicalDeviceProperties(device, &base);
  info.api_version = base.apiVersion;

  VkPhysicalDeviceSubgroupProperties subgroup{
      VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_SUBGROUP_PROPERTIES};
  VkPhysicalDeviceDriverProperties driver{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_DRIVER_PROPERTIES};
  VkPhysicalDeviceMaintenance3Properties maintenance3{
      VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_MAINTENANCE_3_PROPERTIES};
  VkPhysicalDeviceProperties2 properties{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_PROPERTIES_2};
  properties.pNext = &maintenance3;
  maintenance3.pNext = &subgroup;
  if (base.apiVersion >= VK_API_VERSION_1_2) subgroup.pNext = &driver;  // core in 1.2
  vkGetPhysicalDeviceProperties2(device, &properties);

  const VkPhysicalDeviceLimits& limits = base.limits;
  info.name = base.deviceName;
  info.type = typeName(base.deviceType);
  info.vendor_id = base.vendorID;
  if (base.apiVersion >= VK_API_VERSION_1_2) {
    info.driver_name = driver.driverName;
    info.driver_info = driver.driverInfo;
  }
  info.max_storage_buffer_range = limits.maxStorageBufferRange;
  info.min_storage_buffer_offset_alignment = limits.minStorageBufferOffsetAlignment;
  info.max_compute_shared_memory = limits.maxComputeSharedMemorySize;
  info.max_workgroup_invocations = limits.maxComputeWorkGroupInvocations;
  for (int i = 0; i < 3; ++i) {
    info.max_workgroup_size[i] = limits.maxComputeWorkGroupSize[i];
    info.max_workgroup_count[i] = limits.maxComputeWorkGroupCount[i];
  }
  info.max_push_constants_size = limits.maxPushConstantsSize;
  info.timestamp_period_ns = limits.timestampPeriod;
  info.subgroup_size = subgroup.subgroupSize;
  const bool compute_subgroups = (subgroup.supportedStages & VK_SHADER_STAGE_COMPUTE_BIT) != 0;
  info.subgroup_arithmetic =
      compute_subgroups && (subgroup.supportedOperations & VK_SUBGROUP_FEATURE_ARITHMETIC_BIT);
  info.subgroup_ballot =
      compute_subgroups && (subgroup.supportedOperations & VK_SUBGROUP_FEATURE_BALLOT_BIT);
  info.subgroup_shuffle =
      compute_subgroups && (subgroup.supportedOperations & VK_SUBGROUP_FEATURE_SHUFFLE_BIT);

  info.max_memory_allocation_size = maintenance3.maxMemoryAllocationSize;

  if (hasDeviceExtension(device, VK_EXT_SHADER_ATOMIC_FLOAT_EXTENSION_NAME)) {
    VkPhysicalDeviceShaderAtomicFloatFeaturesEXT atomic_float{
        VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_SHADER_ATOMIC_FLOAT_FEATURES_EXT};
    VkPhysicalDeviceShaderAtomicFloat2FeaturesEXT atomic_float2{
        VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_SHADER_ATOMIC_FLOAT_2_FEATURES_EXT};
    const bool has_float2 = hasDeviceExtension(device, VK_EXT_SHADER_ATOMIC_FLOAT_2_EXTENSION_NAME);
    if (has_float2) atomic_float.pNext = &atomic_float2;
    VkPhysicalDeviceFeatures2 features{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_FEATURES_2};
    features.pNext = &atomic_float;
    vkGetPhysicalDeviceFeatures2(device, &features);
    info.float_atomic_add = atomic_float.shaderBufferFloat32AtomicAdd == VK_TRUE;
    info.float_atomic_min_max = has_float2 && atomic_float2.shaderBufferFloat32AtomicMinMax;
  }

  uint32_t family_count = 0;
  vkGetPhysicalDeviceQueueFamilyProperties(device, &family_count, nullptr);
  std::vector<VkQueueFamilyProperties> families(family_count);
  vkGetPhysicalDeviceQueueFamilyProperties(device, &family_count, families.data());
  // Prefer a compute-only family (async compute on discrete GPUs), else any with compute.
  for (int pass = 0; pass < 2 && info.compute_queue_family < 0; ++pass) {
    for (uint32_t f = 0; f < family_count; ++f) {
      const VkQueueFlags flags = families[f].queueFlags;
      if (!(flags & VK_QUEUE_COMPUTE_BIT)) continue;
      if (pass == 0 && (flags & VK_QUEUE_GRAPHICS_BIT)) continue;
      info.compute_queue_family = static_cast<int>(f);
      info.timestamp_valid_bits = families[f].timestampValidBits;
      break;
    }
  }

  VkPhysicalDeviceMemoryProperties memory{};
  vkGetPhysicalDeviceMemoryProperties(device, &memory);
  for (uint32_t h = 0; h < memory.memoryHeapCount; ++h)
    if (memory.memoryHeaps[h].flags & VK_MEMORY_HEAP_DEVICE_LOCAL_BIT)
      info.device_local_bytes =
          std::max<uint64_t>(info.device_local_bytes, memory.memoryHeaps[h].size);
  constexpr VkMemoryPropertyFlags kUnified =
      VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT | VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT;
  for (uint32_t t = 0; t < memory.memoryTypeCount; ++t)
    if ((memory.memoryTypes[t].propertyFlags & kUnified) == kUnified) info.unified_memory = true;
  return info;
}

std::string describe(const std::vector<DeviceInfo>& devices) {
  if (devices.empty()) return "no Vulkan devices at all (is mesa-vulkan-drivers installed?)";
  std::string text;
  for (const auto& d : devices) {
    if (!text.empty()) text += "; ";
    text += std::to_string(d.index) + ": " + d.name + " (" + d.type + ")";
  }
  return text;
}

}  // namespace

std::string DeviceInfo::apiVersionString() const {
  return std::to_string(VK_API_VERSION_MAJOR(api_version)) + "." +
         std::to_string(VK_API_VERSION_MINOR(api_version)) + "." +
         std::to_string(VK_API_VERSION_PATCH(api_version));
}

std::vector<DeviceInfo> queryDevices(VkInstance instance) {
  uint32_t count = 0;
  check(vkEnumeratePhysicalDevices(instance, &count, nullptr), "vkEnumeratePhysicalDevices");
  std::vector<VkPhysicalDevice> handles(count);
  check(vkEnumeratePhysicalDevices(instance, &count, handles.data()), "vkEnumeratePhysicalDevices");
  std::vector<DeviceInfo> devices;
  for (uint32_t i = 0; i < count; ++i) devices.push_back(queryDevice(handles[i], i));
  return devices;
}

const DeviceInfo& chooseDevice(const std::vector<DeviceInfo>& devices, std::string_view selector) {
  const DeviceInfo* best = nullptr;
  const bool by_index =
      !selector.empty() && std::all_of(selector.begin(), selector.end(), [](char c) {
        return std::isdigit(static_cast<unsigned char>(c)) != 0;
      });
  const std::string needle = lower(selector);
  for (const auto& d : devices) {
    if (!d.usable() || d.api_version < VK_API_VERSION_1_1) continue;
    if (by_index) {
      if (std::to_string(d.index) == selector) return d;
      continue;
    }
    if (!needle.empty() && lower(d.name).find(needle) == std::string::npos &&
        lower(d.driver_name).find(needle) == std::string::npos)
      continue;
    if (best == nullptr || typeRank(d.type) < typeRank(best->type)) best = &d;
  }
  if (best == nullptr) {
    const std::string wanted = selector.empty()
                                   ? std::string("a usable Vulkan 1.1 device with a compute queue")
                                   : "a usable device matching '" + std::string(selector) + "'";
    throw std::runtime_error("no Vulkan device found: wanted " + wanted +
                             "; devices: " + describe(devices));
  }
  return *best;
}

std::string deviceSelectorFromEnvironment() {
  const char* value = std::getenv("SEMAP_VK_DEVICE");
  return value != nullptr ? std::string(value) : std::string();
}

nlohmann::json toJson(const DeviceInfo& d) {
  return {
      {"index", d.index},
      {"name", d.name},
      {"type", d.type},
      {"driver", d.driver_name},
      {"driver_info", d.driver_info},
      {"api_version", d.apiVersionString()},
      {"vendor_id", d.vendor_id},
      {"usable", d.usable()},
      {"compute_queue_family", d.compute_queue_family},
      {"timestamps", d.timestamp_valid_bits > 0},
      {"timestamp_period_ns", d.timestamp_period_ns},
      {"max_storage_buffer_range", d.max_storage_buffer_range},
      {"max_memory_allocation_size", d.max_memory_allocation_size},
      {"max_compute_shared_memory", d.max_compute_shared_memory},
      {"max_workgroup_invocations", d.max_workgroup_invocations},
      {"max_workgroup_size",
       {d.max_workgroup_size[0], d.max_workgroup_size[1], d.max_workgroup_size[2]}},
      {"max_workgroup_count",
       {d.max_workgroup_count[0], d.max_workgroup_count[1], d.max_workgroup_count[2]}},
      {"max_push_constants_size", d.max_push_constants_size},
      {"subgroup_size", d.subgroup_size},
      {"subgroup_arithmetic", d.subgroup_arithmetic},
      {"subgroup_ballot", d.subgroup_ballot},
      {"subgroup_shuffle", d.subgroup_shuffle},
      {"float_atomic_add", d.float_atomic_add},
      {"float_atomic_min_max", d.float_atomic_min_max},
      {"device_local_bytes", d.device_local_bytes},
      {"unified_memory", d.unified_memory},
  };
}

}  // namespace semap::gpu
