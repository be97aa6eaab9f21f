// One checking helper for every VkResult: a failure becomes a gpu::VulkanError that names the
// call that failed and the result code, so an error at the edge reads like
// "vkCreateDevice: VK_ERROR_INITIALIZATION_FAILED".
#pragma once

#include <vulkan/vulkan.h>

#include <stdexcept>
#include <string>
#include <string_view>

namespace semap::gpu {

class VulkanError : public std::runtime_error {
 public:
  VulkanError(std::string_view what, VkResult result);
  VkResult result() const { return result_; }

 private:
  VkResult result_;
};

// The enumerator's name, for example "VK_ERROR_OUT_OF_DEVICE_MEMORY".
std::string_view resultName(VkResult result);

// Throws VulkanError unless `result` is VK_SUCCESS. `what` names the call (and its object).
inline void check(VkResult result, std::string_view what) {
  if (result != VK_SUCCESS) throw VulkanError(what, result);
}

}  // namespace semap::gpu
