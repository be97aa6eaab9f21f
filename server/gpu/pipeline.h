// A compute pipeline built from embedded SPIR-V: its descriptor set layout (N storage
// buffers at bindings 0..N-1, set 0), push-constant range and specialisation constants.
// semap's kernels follow one convention so that this one class serves all of them:
// storage buffers only, set 0, constant_id 0 = workgroup size x, further ids kernel-defined.
#pragma once

#include <vulkan/vulkan.h>

#include <cstdint>
#include <span>
#include <string>
#include <vector>

namespace semap::gpu {

class Context;

struct PipelineDesc {
  std::string name;                      // for errors and timings, e.g. "scan_tiles_u32"
  std::span<const uint32_t> spirv;       // from a generated "shaders/<name>.h"
  uint32_t storage_buffers = 0;          // bindings 0..storage_buffers-1
  uint32_t push_constant_bytes = 0;      // must be <= maxPushConstantsSize
  std::vector<uint32_t> specialization;  // values of constant_id 0, 1, 2, ...
};

class Pipeline {
 public:
  Pipeline(Context& context, PipelineDesc desc);
  ~Pipeline();
  Pipeline(const Pipeline&) = delete;
  Pipeline& operator=(const Pipeline&) = delete;

  const std::string& name() const { return desc_.name; }
  uint32_t storageBuffers() const { return desc_.storage_buffers; }
  uint32_t pushConstantBytes() const { return desc_.push_constant_bytes; }
  uint32_t specialization(size_t id) const { return desc_.specialization.at(id); }
  VkPipeline handle() const { return pipeline_; }
  VkPipelineLayout layout() const { return layout_; }
  VkDescriptorSetLayout setLayout() const { return set_layout_; }

 private:
  void release();

  Context& context_;
  PipelineDesc desc_;
  VkShaderModule module_ = VK_NULL_HANDLE;
  VkDescriptorSetLayout set_layout_ = VK_NULL_HANDLE;
  VkPipelineLayout layout_ = VK_NULL_HANDLE;
  VkPipeline pipeline_ = VK_NULL_HANDLE;
};

}  // namespace semap::gpu
