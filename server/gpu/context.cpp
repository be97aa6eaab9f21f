#include "gpu/context.h"

#include <cmath>
#include <cstring>
#include <stdexcept>

#include "core/paths.h"
#include "gpu/vk_check.h"

namespace semap::gpu {
namespace {

bool deviceHasExtension(VkPhysicalDevice device, const char* name) {
  uint32_t count = 0;
  check(vkEnumerateDeviceExtensionProperties(device, nullptr, &count, nullptr),
        "vkEnumerateDeviceExtensionProperties");
  std::vector<VkExtensionProperties> extensions(count);
  check(vkEnumerateDeviceExtensionProperties(device, nullptr, &count, extensions.data()),
        "vkEnumerateDeviceExtensionProperties");
  for (const auto& e : extensions)
    if (std::strcmp(e.extensionName, name) == 0) return true;
  return false;
}

// Owns a VkFence for the duration of one submission.
class ScopedFence {
 public:
  explicit ScopedFence(VkDevice device) : device_(device) {
    VkFenceCreateInfo info{VK_STRUCTURE_TYPE_FENCE_CREATE_INFO};
    check(vkCreateFence(device_, &info, nullptr, &fence_), "vkCreateFence");
  }
  ~ScopedFence() {
    if (fence_ != VK_NULL_HANDLE) vkDestroyFence(device_, fence_, nullptr);
  }
  ScopedFence(const ScopedFence&) = delete;
  ScopedFence& operator=(const ScopedFence&) = delete;
  VkFence get() const { return fence_; }
  // Leaves the fence alive: a submission that timed out may still signal it later.
  void release() { fence_ = VK_NULL_HANDLE; }

 private:
  VkDevice device_;
  VkFence fence_ = VK_NULL_HANDLE;
};

}  // namespace

void ContextOptions::validate() const {
  if (!(submit_timeout_s > 0) || !std::isfinite(submit_timeout_s))
    throw std::invalid_argument(
        "gpu context: submit_timeout_s must be a positive number of seconds");
}

Context::Context(const ContextOptions& options) : options_(options) {
  options_.validate();
  instance_ = std::make_unique<Instance>(InstanceOptions{.validation = options_.validation});
  const std::vector<DeviceInfo> devices = queryDevices(instance_->handle());
  const std::string selector =
      options_.device.empty() ? deviceSelectorFromEnvironment() : options_.device;
  info_ = chooseDevice(devices, selector);
  vkGetPhysicalDeviceMemoryProperties(info_.handle, &memory_);

  const float priority = 1.0f;
  VkDeviceQueueCreateInfo queue_info{VK_STRUCTURE_TYPE_DEVICE_QUEUE_CREATE_INFO};
  queue_info.queueFamilyIndex = queueFamily();
  queue_info.queueCount = 1;
  queue_info.pQueuePriorities = &priority;

  // Optional features are enabled exactly when DeviceInfo says the device has them.
  std::vector<const char*> extensions;
  VkPhysicalDeviceShaderAtomicFloatFeaturesEXT atomic_float{
      VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_SHADER_ATOMIC_FLOAT_FEATURES_EXT};
  VkPhysicalDeviceShaderAtomicFloat2FeaturesEXT atomic_float2{
      VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_SHADER_ATOMIC_FLOAT_2_FEATURES_EXT};
  VkPhysicalDeviceFeatures2 features{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_FEATURES_2};
  void** tail = &features.pNext;
  if (info_.float_atomic_add &&
      deviceHasExtension(info_.handle, VK_EXT_SHADER_ATOMIC_FLOAT_EXTENSION_NAME)) {
    extensions.push_back(VK_EXT_SHADER_ATOMIC_FLOAT_EXTENSION_NAME);
    atomic_float.shaderBufferFloat32AtomicAdd = VK_TRUE;
    atomic_float.shaderBufferFloat32Atomics = VK_TRUE;
    *tail = &atomic_float;
    tail = &atomic_float.pNext;
  }
  if (info_.float_atomic_min_max &&
      deviceHasExtension(info_.handle, VK_EXT_SHADER_ATOMIC_FLOAT_2_EXTENSION_NAME)) {
    extensions.push_back(VK_EXT_SHADER_ATOMIC_FLOAT_2_EXTENSION_NAME);
    atomic_float2.shaderBufferFloat32AtomicMinMax = VK_TRUE;
    *tail = &atomic_float2;
  }

  VkDeviceCreateInfo device_info{VK_STRUCTURE_TYPE_DEVICE_CREATE_INFO};
  device_info.pNext = &features;
  device_info.queueCreateInfoCount = 1;
  device_info.pQueueCreateInfos = &queue_info;
  device_info.enabledExtensionCount = static_cast<uint32_t>(extensions.size());
  device_info.ppEnabledExtensionNames = extensions.data();
  check(vkCreateDevice(info_.handle, &device_info, nullptr, &device_),
        "vkCreateDevice (" + info_.name + ")");
  vkGetDeviceQueue(device_, queueFamily(), 0, &queue_);

  try {
    pipeline_cache_ =
        std::make_unique<PipelineCache>(info_.handle, device_, cacheDir(options_.cache_dir));
    VkCommandPoolCreateInfo pool_info{VK_STRUCTURE_TYPE_COMMAND_POOL_CREATE_INFO};
    pool_info.flags = VK_COMMAND_POOL_CREATE_RESET_COMMAND_BUFFER_BIT;
    pool_info.queueFamilyIndex = queueFamily();
    check(vkCreateCommandPool(device_, &pool_info, nullptr, &one_shot_pool_),
          "vkCreateCommandPool");
  } catch (...) {
    pipeline_cache_.reset();
    vkDestroyDevice(device_, nullptr);
    throw;
  }
}

Context::~Context() {
  if (device_ != VK_NULL_HANDLE) {
    vkDeviceWaitIdle(device_);
    pipeline_cache_.reset();  // saved while its device is alive
    vkDestroyCommandPool(device_, one_shot_pool_, nullptr);
    vkDestroyDevice(device_, nullptr);
  }
}

void Context::runOneShot(const std::function<void(VkCommandBuffer)>& record) {
  std::lock_guard lock(one_shot_mutex_);
  VkCommandBufferAllocateInfo allocate{VK_STRUCTURE_TYPE_COMMAND_BUFFER_ALLOCATE_INFO};
  allocate.commandPool = one_shot_pool_;
  allocate.level = VK_COMMAND_BUFFER_LEVEL_PRIMARY;
  allocate.commandBufferCount = 1;
  VkCommandBuffer commands = VK_NULL_HANDLE;
  check(vkAllocateCommandBuffers(device_, &allocate, &commands), "vkAllocateCommandBuffers");
  struct Free {
    VkDevice device;
    VkCommandPool pool;
    VkCommandBuffer commands;
    ~Free() { vkFreeCommandBuffers(device, pool, 1, &commands); }
  } free_later{device_, one_shot_pool_, commands};

  VkCommandBufferBeginInfo begin{VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO};
  begin.flags = VK_COMMAND_BUFFER_USAGE_ONE_TIME_SUBMIT_BIT;
  check(vkBeginCommandBuffer(commands, &begin), "vkBeginCommandBuffer");
  record(commands);
  check(vkEndCommandBuffer(commands), "vkEndCommandBuffer");
  submitAndWait(commands);
}

int Context::findMemoryType(uint32_t allowed_types, VkMemoryPropertyFlags required,
                            VkMemoryPropertyFlags preferred) const {
  int fallback = -1;
  for (uint32_t i = 0; i < memory_.memoryTypeCount; ++i) {
    if (!(allowed_types & (1u << i))) continue;
    const VkMemoryPropertyFlags flags = memory_.memoryTypes[i].propertyFlags;
    if ((flags & required) != required) continue;
    if ((flags & preferred) == preferred) return static_cast<int>(i);
    if (fallback < 0) fallback = static_cast<int>(i);
  }
  return fallback;
}

VkMemoryPropertyFlags Context::memoryTypeFlags(uint32_t type_index) const {
  return memory_.memoryTypes[type_index].propertyFlags;
}

void Context::submitAndWait(VkCommandBuffer commands) {
  ScopedFence fence(device_);
  VkSubmitInfo submit{VK_STRUCTURE_TYPE_SUBMIT_INFO};
  submit.commandBufferCount = 1;
  submit.pCommandBuffers = &commands;
  {
    std::lock_guard lock(queue_mutex_);
    check(vkQueueSubmit(queue_, 1, &submit, fence.get()), "vkQueueSubmit");
  }
  const auto timeout_ns = static_cast<uint64_t>(options_.submit_timeout_s * 1e9);
  const VkFence handle = fence.get();
  const VkResult result = vkWaitForFences(device_, 1, &handle, VK_TRUE, timeout_ns);
  if (result == VK_TIMEOUT) {
    fence.release();
    throw std::runtime_error("GPU submission did not finish within " +
                             std::to_string(options_.submit_timeout_s) + " s on " + info_.name);
  }
  check(result, "vkWaitForFences");
}

}  // namespace semap::gpu
