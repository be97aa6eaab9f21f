// The Vulkan device semap computes on: instance, chosen physical device, logical device, one
// compute queue and a command pool. Everything else in gpu/ borrows a Context&, which must
// outlive it.
//
// Usage:
//   gpu::Context context({.device = "llvmpipe", .validation = true});
//   gpu::Buffer data(context, bytes, gpu::MemoryUsage::Device);
//   gpu::Recorder recorder(context);  ... recorder.submitAndWait();
#pragma once

#include <vulkan/vulkan.h>

#include <filesystem>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "gpu/device_info.h"
#include "gpu/instance.h"
#include "gpu/pipeline_cache.h"

namespace semap::gpu {

struct ContextOptions {  // not JSON: its device selector is saved by its users
  // Device selector (index or name substring, see chooseDevice); empty = SEMAP_VK_DEVICE,
  // and if that is unset too, the best device (a discrete GPU, else lavapipe).
  std::string device;
  // Enable the Khronos validation layer and record its messages (tests always do).
  bool validation = false;
  // A submission that has not finished after this long is reported as an error instead of
  // waiting forever on a hung device. Seconds.
  double submit_timeout_s = 600.0;
  // Where compiled pipelines are kept between processes (gpu/pipeline_cache.h); empty: the
  // default cache directory (core/paths.h: cacheDir).
  std::filesystem::path cache_dir;

  void validate() const;  // throws std::invalid_argument naming the bad field
};

class Context {
 public:
  explicit Context(const ContextOptions& options = {});
  ~Context();
  Context(const Context&) = delete;
  Context& operator=(const Context&) = delete;

  const DeviceInfo& info() const { return info_; }
  const ContextOptions& options() const { return options_; }
  VkDevice device() const { return device_; }
  VkPhysicalDevice physicalDevice() const { return info_.handle; }
  uint32_t queueFamily() const { return static_cast<uint32_t>(info_.compute_queue_family); }

  // A memory type index with `required` flags among `allowed_types` (a bit mask from
  // VkMemoryRequirements), preferring one that also has `preferred`; -1 if none.
  int findMemoryType(uint32_t allowed_types, VkMemoryPropertyFlags required,
                     VkMemoryPropertyFlags preferred = 0) const;
  VkMemoryPropertyFlags memoryTypeFlags(uint32_t type_index) const;

  // The cache every Pipeline is compiled through, saved to disk when the Context goes.
  const PipelineCache& pipelineCache() const { return *pipeline_cache_; }

  // Submits one primary command buffer and blocks until the device has executed it.
  // Thread-safe (submissions are serialised on the queue).
  void submitAndWait(VkCommandBuffer commands);

  // Records `record` into a fresh command buffer, submits it and waits: for transfers and
  // other one-off work outside a Recorder. Thread-safe.
  void runOneShot(const std::function<void(VkCommandBuffer)>& record);

  // Validation-layer messages (empty when validation is off). See Instance.
  std::vector<std::string> validationMessages() const { return instance_->validationMessages(); }
  void clearValidationMessages() { instance_->clearValidationMessages(); }
  bool validationEnabled() const { return instance_->validationEnabled(); }

 private:
  ContextOptions options_;
  std::unique_ptr<Instance> instance_;
  DeviceInfo info_;
  VkPhysicalDeviceMemoryProperties memory_{};
  VkDevice device_ = VK_NULL_HANDLE;
  VkQueue queue_ = VK_NULL_HANDLE;
  std::unique_ptr<PipelineCache> pipeline_cache_;
  VkCommandPool one_shot_pool_ = VK_NULL_HANDLE;  // guarded by one_shot_mutex_
  std::mutex one_shot_mutex_;
  std::mutex queue_mutex_;  // guards queue_ (vkQueueSubmit needs external sync)
};

}  // namespace semap::gpu
