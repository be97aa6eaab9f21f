// The Vulkan instance, optionally with the Khronos validation layer. Every message the layer
// reports (warning or error) is kept in a log that tests inspect: in semap a validation
// message is a bug, so the test fixtures fail on any.
#pragma once

#include <vulkan/vulkan.h>

#include <mutex>
#include <string>
#include <vector>

namespace semap::gpu {

struct InstanceOptions {  // not JSON: a debugging switch
  // Enable VK_LAYER_KHRONOS_validation; throws if the layer is not installed. The
  // environment variable SEMAP_VK_VALIDATION=1 turns it on as well.
  bool validation = false;
};

class Instance {
 public:
  explicit Instance(const InstanceOptions& options = {});
  ~Instance();
  Instance(const Instance&) = delete;
  Instance& operator=(const Instance&) = delete;

  VkInstance handle() const { return instance_; }
  bool validationEnabled() const { return messenger_ != VK_NULL_HANDLE; }
  std::vector<VkPhysicalDevice> physicalDevices() const;

  // Validation messages since creation or the last clear, in order. Thread-safe.
  std::vector<std::string> validationMessages() const;
  void clearValidationMessages();

 private:
  static VKAPI_ATTR VkBool32 VKAPI_CALL onMessage(VkDebugUtilsMessageSeverityFlagBitsEXT severity,
                                                  VkDebugUtilsMessageTypeFlagsEXT type,
                                                  const VkDebugUtilsMessengerCallbackDataEXT* data,
                                                  void* user);

  VkInstance instance_ = VK_NULL_HANDLE;
  VkDebugUtilsMessengerEXT messenger_ = VK_NULL_HANDLE;
  mutable std::mutex messages_mutex_;
  std::vector<std::string> messages_;  // written by the layer's callback, any thread
};

}  // namespace semap::gpu
