#include "gpu/recorder.h"

#include <algorithm>
#include <stdexcept>

#include "gpu/buffer.h"
#include "gpu/context.h"
#include "gpu/pipeline.h"
#include "gpu/vk_check.h"

namespace semap::gpu {
namespace {

// Timestamps one recording can hold; a recording is one pipeline run of a few stages.
constexpr uint32_t kMaxTimestamps = 256;
// Descriptor sets per pool (and storage buffers per set on average); more pools are added
// as needed, so this only trades a little memory against the number of pools.
constexpr uint32_t kSetsPerPool = 128;
constexpr uint32_t kBuffersPerSet = 8;

constexpr VkPipelineStageFlags kWorkStages =
    VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT | VK_PIPELINE_STAGE_TRANSFER_BIT;
// Where the next command may consume earlier writes: as work, or as indirect arguments.
constexpr VkPipelineStageFlags kConsumingStages = kWorkStages | VK_PIPELINE_STAGE_DRAW_INDIRECT_BIT;

}  // namespace

Grid Grid::linear(uint64_t groups, const DeviceInfo& device) {
  const uint64_t max_x = device.max_workgroup_count[0];
  const uint64_t max_y = device.max_workgroup_count[1];
  Grid grid;
  grid.x = static_cast<uint32_t>(std::clamp<uint64_t>(groups, 1, max_x));
  const uint64_t y = (groups + grid.x - 1) / grid.x;
  if (y > max_y)
    throw std::invalid_argument("dispatch of " + std::to_string(groups) +
                                " workgroups exceeds the device's grid");
  grid.y = static_cast<uint32_t>(std::max<uint64_t>(y, 1));
  return grid;
}

Recorder::Recorder(Context& context) : context_(context) {
  VkCommandPoolCreateInfo pool_info{VK_STRUCTURE_TYPE_COMMAND_POOL_CREATE_INFO};
  pool_info.flags = VK_COMMAND_POOL_CREATE_RESET_COMMAND_BUFFER_BIT;
  pool_info.queueFamilyIndex = context.queueFamily();
  check(vkCreateCommandPool(context.device(), &pool_info, nullptr, &pool_), "vkCreateCommandPool");

  VkCommandBufferAllocateInfo allocate{VK_STRUCTURE_TYPE_COMMAND_BUFFER_ALLOCATE_INFO};
  allocate.commandPool = pool_;
  allocate.level = VK_COMMAND_BUFFER_LEVEL_PRIMARY;
  allocate.commandBufferCount = 1;
  VkResult result = vkAllocateCommandBuffers(context.device(), &allocate, &commands_);
  if (result == VK_SUCCESS && context.info().timestamp_valid_bits > 0) {
    VkQueryPoolCreateInfo query_info{VK_STRUCTURE_TYPE_QUERY_POOL_CREATE_INFO};
    query_info.queryType = VK_QUERY_TYPE_TIMESTAMP;
    query_info.queryCount = kMaxTimestamps;
    result = vkCreateQueryPool(context.device(), &query_info, nullptr, &queries_);
  }
  if (result != VK_SUCCESS) {
    vkDestroyCommandPool(context.device(), pool_, nullptr);
    throw VulkanError("creating a command recorder", result);
  }
}

Recorder::~Recorder() {
  const VkDevice device = context_.device();
  for (VkDescriptorPool p : descriptor_pools_) vkDestroyDescriptorPool(device, p, nullptr);
  if (queries_ != VK_NULL_HANDLE) vkDestroyQueryPool(device, queries_, nullptr);
  vkDestroyCommandPool(device, pool_, nullptr);  // frees commands_
}

const DeviceInfo& Recorder::device() const { return context_.info(); }

void Recorder::begin() {
  if (state_ == State::Recording) return;
  const VkDevice device = context_.device();
  check(vkResetCommandBuffer(commands_, 0), "vkResetCommandBuffer");
  for (VkDescriptorPool p : descriptor_pools_)
    check(vkResetDescriptorPool(device, p, 0), "vkResetDescriptorPool");
  // Keep one pool; the others were overflow of a previous recording.
  while (descriptor_pools_.size() > 1) {
    vkDestroyDescriptorPool(device, descriptor_pools_.back(), nullptr);
    descriptor_pools_.pop_back();
  }
  written_.clear();
  read_.clear();
  timestamp_labels_.clear();
  timings_.clear();

  VkCommandBufferBeginInfo info{VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO};
  info.flags = VK_COMMAND_BUFFER_USAGE_ONE_TIME_SUBMIT_BIT;
  check(vkBeginCommandBuffer(commands_, &info), "vkBeginCommandBuffer");
  if (queries_ != VK_NULL_HANDLE) vkCmdResetQueryPool(commands_, queries_, 0, kMaxTimestamps);
  state_ = State::Recording;
}

VkCommandBuffer Recorder::commandBuffer() {
  begin();
  return commands_;
}

// Inserts one global memory barrier when this command reads or writes what an earlier
// command since the last barrier wrote, or writes what one read. Global barriers are what
// drivers execute for buffer barriers anyway, and they keep the bookkeeping to two sets.
void Recorder::track(std::span<const Binding> bindings) {
  bool hazard = false;
  for (const Binding& b : bindings) {
    const VkBuffer handle = b.buffer->handle();
    const bool writes = b.access != Access::Read;
    if (written_.contains(handle) || (writes && read_.contains(handle))) hazard = true;
  }
  if (hazard) {
    VkMemoryBarrier barrier{VK_STRUCTURE_TYPE_MEMORY_BARRIER};
    barrier.srcAccessMask = VK_ACCESS_SHADER_WRITE_BIT | VK_ACCESS_TRANSFER_WRITE_BIT;
    barrier.dstAccessMask = VK_ACCESS_SHADER_READ_BIT | VK_ACCESS_SHADER_WRITE_BIT |
                            VK_ACCESS_TRANSFER_READ_BIT | VK_ACCESS_TRANSFER_WRITE_BIT |
                            VK_ACCESS_INDIRECT_COMMAND_READ_BIT;
    vkCmdPipelineBarrier(commands_, kWorkStages, kConsumingStages, 0, 1, &barrier, 0, nullptr, 0,
                         nullptr);
    written_.clear();
    read_.clear();
  }
  for (const Binding& b : bindings) {
    if (b.access != Access::Write) read_.insert(b.buffer->handle());
    if (b.access != Access::Read) written_.insert(b.buffer->handle());
  }
}

VkDescriptorSet Recorder::allocateSet(VkDescriptorSetLayout layout) {
  const VkDevice device = context_.device();
  for (int attempt = 0; attempt < 2; ++attempt) {
    if (!descriptor_pools_.empty()) {
      VkDescriptorSetAllocateInfo info{VK_STRUCTURE_TYPE_DESCRIPTOR_SET_ALLOCATE_INFO};
      info.descriptorPool = descriptor_pools_.back();
      info.descriptorSetCount = 1;
      info.pSetLayouts = &layout;
      VkDescriptorSet set = VK_NULL_HANDLE;
      const VkResult result = vkAllocateDescriptorSets(device, &info, &set);
      if (result == VK_SUCCESS) return set;
      if (result != VK_ERROR_OUT_OF_POOL_MEMORY && result != VK_ERROR_FRAGMENTED_POOL)
        check(result, "vkAllocateDescriptorSets");
    }
    const VkDescriptorPoolSize size{VK_DESCRIPTOR_TYPE_STORAGE_BUFFER,
                                    kSetsPerPool * kBuffersPerSet};
    VkDescriptorPoolCreateInfo pool_info{VK_STRUCTURE_TYPE_DESCRIPTOR_POOL_CREATE_INFO};
    pool_info.maxSets = kSetsPerPool;
    pool_info.poolSizeCount = 1;
    pool_info.pPoolSizes = &size;
    VkDescriptorPool pool = VK_NULL_HANDLE;
    check(vkCreateDescriptorPool(device, &pool_info, nullptr, &pool), "vkCreateDescriptorPool");
    descriptor_pools_.push_back(pool);
  }
  throw std::runtime_error("could not allocate a descriptor set from a fresh pool");
}

void Recorder::dispatch(const Pipeline& pipeline, std::span<const Binding> bindings,
                        std::span<const std::byte> push_constants, Grid groups) {
  const DeviceInfo& device = context_.info();
  const std::string where = "dispatch of '" + pipeline.name() + "': ";
  for (int axis = 0; axis < 3; ++axis) {
    const uint32_t count = axis == 0 ? groups.x : axis == 1 ? groups.y : groups.z;
    if (count == 0 || count > device.max_workgroup_count[axis])
      throw std::invalid_argument(where + "workgroup count " + std::to_string(count) + " on axis " +
                                  std::to_string(axis) + " outside [1, " +
                                  std::to_string(device.max_workgroup_count[axis]) + "]");
  }
  bind(pipeline, bindings, push_constants, nullptr);
  vkCmdDispatch(commands_, groups.x, groups.y, groups.z);
}

void Recorder::dispatchIndirect(const Pipeline& pipeline, std::span<const Binding> bindings,
                                std::span<const std::byte> push_constants, const Buffer& arguments,
                                VkDeviceSize offset) {
  if (offset % 4 != 0 || offset > arguments.size() || arguments.size() - offset < 12)
    throw std::invalid_argument("indirect dispatch of '" + pipeline.name() +
                                "': the arguments need 12 bytes at a multiple of 4 in '" +
                                arguments.name() + "'");
  bind(pipeline, bindings, push_constants, &arguments);
  vkCmdDispatchIndirect(commands_, arguments.handle(), offset);
}

void Recorder::bind(const Pipeline& pipeline, std::span<const Binding> bindings,
                    std::span<const std::byte> push_constants, const Buffer* arguments) {
  const DeviceInfo& device = context_.info();
  const std::string where = "dispatch of '" + pipeline.name() + "': ";
  if (bindings.size() != pipeline.storageBuffers())
    throw std::invalid_argument(where + std::to_string(bindings.size()) + " bindings, expected " +
                                std::to_string(pipeline.storageBuffers()));
  if (push_constants.size() != pipeline.pushConstantBytes())
    throw std::invalid_argument(where + std::to_string(push_constants.size()) +
                                " bytes of push constants, expected " +
                                std::to_string(pipeline.pushConstantBytes()));
  std::vector<VkDescriptorBufferInfo> infos(bindings.size());
  for (size_t i = 0; i < bindings.size(); ++i) {
    const Binding& b = bindings[i];
    if (b.buffer == nullptr || !*b.buffer)
      throw std::invalid_argument(where + "binding " + std::to_string(i) + " has no buffer");
    const VkDeviceSize size = b.buffer->size();
    const VkDeviceSize range = b.range == VK_WHOLE_SIZE ? size - std::min(b.offset, size) : b.range;
    if (b.offset >= size || range == 0 || range > size - b.offset)
      throw std::invalid_argument(where + "binding " + std::to_string(i) + " [" +
                                  std::to_string(b.offset) + ", +" + std::to_string(range) +
                                  ") outside buffer '" + b.buffer->name() + "'");
    if (range > device.max_storage_buffer_range)
      throw std::invalid_argument(where + "binding " + std::to_string(i) + " of " +
                                  std::to_string(range) +
                                  " bytes exceeds maxStorageBufferRange; split the data "
                                  "(gpu::SplitArray)");
    if (b.offset % device.min_storage_buffer_offset_alignment != 0)
      throw std::invalid_argument(where + "binding " + std::to_string(i) + " offset " +
                                  std::to_string(b.offset) + " is not a multiple of " +
                                  std::to_string(device.min_storage_buffer_offset_alignment));
    infos[i] = {b.buffer->handle(), b.offset, range};
  }

  begin();
  std::vector<Binding> touched(bindings.begin(), bindings.end());
  if (arguments != nullptr) touched.push_back(read(*arguments));
  track(touched);
  const VkDescriptorSet set = allocateSet(pipeline.setLayout());
  std::vector<VkWriteDescriptorSet> writes(bindings.size());
  for (size_t i = 0; i < bindings.size(); ++i) {
    writes[i] = {VK_STRUCTURE_TYPE_WRITE_DESCRIPTOR_SET};
    writes[i].dstSet = set;
    writes[i].dstBinding = static_cast<uint32_t>(i);
    writes[i].descriptorCount = 1;
    writes[i].descriptorType = VK_DESCRIPTOR_TYPE_STORAGE_BUFFER;
    writes[i].pBufferInfo = &infos[i];
  }
  vkUpdateDescriptorSets(context_.device(), static_cast<uint32_t>(writes.size()), writes.data(), 0,
                         nullptr);
  vkCmdBindPipeline(commands_, VK_PIPELINE_BIND_POINT_COMPUTE, pipeline.handle());
  vkCmdBindDescriptorSets(commands_, VK_PIPELINE_BIND_POINT_COMPUTE, pipeline.layout(), 0, 1, &set,
                          0, nullptr);
  if (!push_constants.empty())
    vkCmdPushConstants(commands_, pipeline.layout(), VK_SHADER_STAGE_COMPUTE_BIT, 0,
                       static_cast<uint32_t>(push_constants.size()), push_constants.data());
}

void Recorder::copy(const Buffer& source, VkDeviceSize source_offset, const Buffer& destination,
                    VkDeviceSize destination_offset, VkDeviceSize bytes) {
  if (bytes == 0) return;
  if (source_offset > source.size() || bytes > source.size() - source_offset ||
      destination_offset > destination.size() || bytes > destination.size() - destination_offset)
    throw std::invalid_argument("copy of " + std::to_string(bytes) + " bytes from '" +
                                source.name() + "' to '" + destination.name() +
                                "' runs past a buffer's end");
  begin();
  const Binding touched[] = {read(source), write(destination)};
  track(touched);
  const VkBufferCopy region{source_offset, destination_offset, bytes};
  vkCmdCopyBuffer(commands_, source.handle(), destination.handle(), 1, &region);
}

void Recorder::fill(const Buffer& destination, uint32_t value, VkDeviceSize offset,
                    VkDeviceSize bytes) {
  const VkDeviceSize size = bytes == VK_WHOLE_SIZE ? destination.size() - offset : bytes;
  if (offset % 4 != 0 || size % 4 != 0 || offset > destination.size() ||
      size > destination.size() - offset)
    throw std::invalid_argument("fill of '" + destination.name() +
                                "': range must be 4-byte aligned and inside the buffer");
  if (size == 0) return;
  begin();
  const Binding touched[] = {write(destination)};
  track(touched);
  vkCmdFillBuffer(commands_, destination.handle(), offset, size, value);
}

void Recorder::timestamp(std::string label) {
  if (queries_ == VK_NULL_HANDLE) return;
  if (timestamp_labels_.size() >= kMaxTimestamps)
    throw std::length_error("more than " + std::to_string(kMaxTimestamps) +
                            " timestamps in one recording");
  begin();
  vkCmdWriteTimestamp(commands_, VK_PIPELINE_STAGE_BOTTOM_OF_PIPE_BIT, queries_,
                      static_cast<uint32_t>(timestamp_labels_.size()));
  timestamp_labels_.push_back(std::move(label));
}

void Recorder::submitAndWait() {
  begin();  // an empty recording is valid
  // Makes every device write visible to host reads (Buffer::download maps memory directly).
  VkMemoryBarrier barrier{VK_STRUCTURE_TYPE_MEMORY_BARRIER};
  barrier.srcAccessMask = VK_ACCESS_SHADER_WRITE_BIT | VK_ACCESS_TRANSFER_WRITE_BIT;
  barrier.dstAccessMask = VK_ACCESS_HOST_READ_BIT;
  vkCmdPipelineBarrier(commands_, kWorkStages, VK_PIPELINE_STAGE_HOST_BIT, 0, 1, &barrier, 0,
                       nullptr, 0, nullptr);
  check(vkEndCommandBuffer(commands_), "vkEndCommandBuffer");
  state_ = State::Submitted;
  context_.submitAndWait(commands_);

  const auto count = static_cast<uint32_t>(timestamp_labels_.size());
  if (count < 2) return;
  std::vector<uint64_t> ticks(count);
  check(vkGetQueryPoolResults(context_.device(), queries_, 0, count, count * sizeof(uint64_t),
                              ticks.data(), sizeof(uint64_t),
                              VK_QUERY_RESULT_64_BIT | VK_QUERY_RESULT_WAIT_BIT),
        "vkGetQueryPoolResults");
  const uint32_t bits = context_.info().timestamp_valid_bits;
  const uint64_t mask = bits >= 64 ? ~0ull : (1ull << bits) - 1;
  const double ns_per_tick = context_.info().timestamp_period_ns;
  for (uint32_t i = 1; i < count; ++i) {
    const uint64_t delta = (ticks[i] - ticks[i - 1]) & mask;
    timings_.push_back({timestamp_labels_[i], static_cast<double>(delta) * ns_per_tick * 1e-6});
  }
}

double Recorder::totalMs() const {
  double total = 0;
  for (const Timing& t : timings_) total += t.ms;
  return total;
}

}  // namespace semap::gpu
