#include "gpu/pipeline.h"

#include <stdexcept>

#include "gpu/context.h"
#include "gpu/vk_check.h"

namespace semap::gpu {

Pipeline::Pipeline(Context& context, PipelineDesc desc)
    : context_(context), desc_(std::move(desc)) {
  if (desc_.spirv.empty()) throw std::invalid_argument("pipeline '" + desc_.name + "': no SPIR-V");
  if (desc_.push_constant_bytes > context.info().max_push_constants_size)
    throw std::invalid_argument("pipeline '" + desc_.name +
                                "': " + std::to_string(desc_.push_constant_bytes) +
                                " bytes of push constants exceed the device's " +
                                std::to_string(context.info().max_push_constants_size));
  const VkDevice device = context.device();
  try {
    VkShaderModuleCreateInfo module_info{VK_STRUCTURE_TYPE_SHADER_MODULE_CREATE_INFO};
    module_info.codeSize = desc_.spirv.size_bytes();
    module_info.pCode = desc_.spirv.data();
    check(vkCreateShaderModule(device, &module_info, nullptr, &module_),
          "vkCreateShaderModule '" + desc_.name + "'");

    std::vector<VkDescriptorSetLayoutBinding> bindings(desc_.storage_buffers);
    for (uint32_t i = 0; i < desc_.storage_buffers; ++i) {
      bindings[i].binding = i;
      bindings[i].descriptorType = VK_DESCRIPTOR_TYPE_STORAGE_BUFFER;
      bindings[i].descriptorCount = 1;
      bindings[i].stageFlags = VK_SHADER_STAGE_COMPUTE_BIT;
    }
    VkDescriptorSetLayoutCreateInfo set_info{VK_STRUCTURE_TYPE_DESCRIPTOR_SET_LAYOUT_CREATE_INFO};
    set_info.bindingCount = desc_.storage_buffers;
    set_info.pBindings = bindings.data();
    check(vkCreateDescriptorSetLayout(device, &set_info, nullptr, &set_layout_),
          "vkCreateDescriptorSetLayout '" + desc_.name + "'");

    const VkPushConstantRange push{VK_SHADER_STAGE_COMPUTE_BIT, 0, desc_.push_constant_bytes};
    VkPipelineLayoutCreateInfo layout_info{VK_STRUCTURE_TYPE_PIPELINE_LAYOUT_CREATE_INFO};
    layout_info.setLayoutCount = 1;
    layout_info.pSetLayouts = &set_layout_;
    layout_info.pushConstantRangeCount = desc_.push_constant_bytes > 0 ? 1 : 0;
    layout_info.pPushConstantRanges = &push;
    check(vkCreatePipelineLayout(device, &layout_info, nullptr, &layout_),
          "vkCreatePipelineLayout '" + desc_.name + "'");

    std::vector<VkSpecializationMapEntry> entries(desc_.specialization.size());
    for (uint32_t i = 0; i < entries.size(); ++i)
      entries[i] = {i, static_cast<uint32_t>(i * sizeof(uint32_t)), sizeof(uint32_t)};
    VkSpecializationInfo specialization{};
    specialization.mapEntryCount = static_cast<uint32_t>(entries.size());
    specialization.pMapEntries = entries.data();
    specialization.dataSize = desc_.specialization.size() * sizeof(uint32_t);
    specialization.pData = desc_.specialization.data();

    VkComputePipelineCreateInfo pipeline_info{VK_STRUCTURE_TYPE_COMPUTE_PIPELINE_CREATE_INFO};
    pipeline_info.stage.sType = VK_STRUCTURE_TYPE_PIPELINE_SHADER_STAGE_CREATE_INFO;
    pipeline_info.stage.stage = VK_SHADER_STAGE_COMPUTE_BIT;
    pipeline_info.stage.module = module_;
    pipeline_info.stage.pName = "main";
    pipeline_info.stage.pSpecializationInfo = entries.empty() ? nullptr : &specialization;
    pipeline_info.layout = layout_;
    check(vkCreateComputePipelines(device, context.pipelineCache().handle(), 1, &pipeline_info,
                                   nullptr, &pipeline_),
          "vkCreateComputePipelines '" + desc_.name + "'");
  } catch (...) {
    release();
    throw;
  }
}

Pipeline::~Pipeline() { release(); }

void Pipeline::release() {
  const VkDevice device = context_.device();
  if (pipeline_ != VK_NULL_HANDLE) vkDestroyPipeline(device, pipeline_, nullptr);
  if (layout_ != VK_NULL_HANDLE) vkDestroyPipelineLayout(device, layout_, nullptr);
  if (set_layout_ != VK_NULL_HANDLE) vkDestroyDescriptorSetLayout(device, set_layout_, nullptr);
  if (module_ != VK_NULL_HANDLE) vkDestroyShaderModule(device, module_, nullptr);
  pipeline_ = VK_NULL_HANDLE;
  layout_ = VK_NULL_HANDLE;
  set_layout_ = VK_NULL_HANDLE;
  module_ = VK_NULL_HANDLE;
}

}  // namespace semap::gpu
