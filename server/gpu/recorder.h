// Records compute work into one command buffer: dispatches, copies, fills and timestamps,
// with the barriers between them inserted automatically from what each command reads and
// writes. Then submits and waits.
//
// Usage:
//   gpu::Recorder rec(context);
//   rec.timestamp("start");
//   rec.dispatch(pipeline, {gpu::readWrite(data), gpu::write(sums)}, push, grid);
//   rec.timestamp("tiles");
//   rec.submitAndWait();          // afterwards: rec.timings(), and buffers can be downloaded
//
// Contract: every buffer named in a command must stay alive until submitAndWait() returns.
// After submitAndWait() the next command starts a new recording (timings are cleared then).
#pragma once

#include <vulkan/vulkan.h>

#include <cstddef>
#include <cstdint>
#include <initializer_list>
#include <span>
#include <string>
#include <unordered_set>
#include <vector>

namespace semap::gpu {

class Buffer;
class Context;
class Pipeline;
struct DeviceInfo;

enum class Access { Read, Write, ReadWrite };

// One storage-buffer binding of a dispatch: a byte range of a buffer and how the kernel uses it.
struct Binding {
  const Buffer* buffer = nullptr;
  VkDeviceSize offset = 0;
  VkDeviceSize range = VK_WHOLE_SIZE;  // to the end of the buffer
  Access access = Access::ReadWrite;
};

inline Binding read(const Buffer& b, VkDeviceSize offset = 0, VkDeviceSize range = VK_WHOLE_SIZE) {
  return {&b, offset, range, Access::Read};
}
inline Binding write(const Buffer& b, VkDeviceSize offset = 0, VkDeviceSize range = VK_WHOLE_SIZE) {
  return {&b, offset, range, Access::Write};
}
inline Binding readWrite(const Buffer& b, VkDeviceSize offset = 0,
                         VkDeviceSize range = VK_WHOLE_SIZE) {
  return {&b, offset, range, Access::ReadWrite};
}

// Workgroup counts of a dispatch. linear() lays `groups` workgroups on a 2-D grid within the
// device's maxComputeWorkGroupCount; kernels recover the index with linearWorkgroupIndex()
// (shaders/common.glsl) and skip the few padding groups.
struct Grid {
  uint32_t x = 1, y = 1, z = 1;
  static Grid linear(uint64_t groups, const DeviceInfo& device);
};

class Recorder {
 public:
  struct Timing {
    std::string label;  // the timestamp's label
    double ms = 0;      // device time from the previous timestamp to this one
  };

  explicit Recorder(Context& context);
  ~Recorder();
  Recorder(const Recorder&) = delete;
  Recorder& operator=(const Recorder&) = delete;

  // Throws std::invalid_argument for a binding count or push size that does not match the
  // pipeline, or a binding outside its buffer or above maxStorageBufferRange.
  void dispatch(const Pipeline& pipeline, std::span<const Binding> bindings,
                std::span<const std::byte> push_constants, Grid groups);
  template <typename Push>
  void dispatch(const Pipeline& pipeline, std::initializer_list<Binding> bindings, const Push& push,
                Grid groups) {
    dispatch(pipeline, std::span<const Binding>(bindings.begin(), bindings.size()),
             std::as_bytes(std::span<const Push>(&push, 1)), groups);
  }

  // As dispatch, with the workgroup counts (three uint32) read from `arguments` at `offset`
  // when the command runs: an earlier command of the recording may compute them. Kernels
  // must not count on more than the device's maxComputeWorkGroupCount (Grid::linear).
  void dispatchIndirect(const Pipeline& pipeline, std::span<const Binding> bindings,
                        std::span<const std::byte> push_constants, const Buffer& arguments,
                        VkDeviceSize offset = 0);
  template <typename Push>
  void dispatchIndirect(const Pipeline& pipeline, std::initializer_list<Binding> bindings,
                        const Push& push, const Buffer& arguments, VkDeviceSize offset = 0) {
    dispatchIndirect(pipeline, std::span<const Binding>(bindings.begin(), bindings.size()),
                     std::as_bytes(std::span<const Push>(&push, 1)), arguments, offset);
  }

  void copy(const Buffer& source, VkDeviceSize source_offset, const Buffer& destination,
            VkDeviceSize destination_offset, VkDeviceSize bytes);
  // Sets [offset, offset + bytes) to `value` in each 32-bit word; bytes a multiple of 4.
  void fill(const Buffer& destination, uint32_t value, VkDeviceSize offset = 0,
            VkDeviceSize bytes = VK_WHOLE_SIZE);

  // Marks a point on the device timeline. A no-op on devices without compute timestamps.
  void timestamp(std::string label);

  void submitAndWait();

  // After submitAndWait(): one entry per timestamp after the first.
  const std::vector<Timing>& timings() const { return timings_; }
  // Device time between the first and the last timestamp, in ms (0 without timestamps).
  double totalMs() const;

  const DeviceInfo& device() const;

  // The command buffer being recorded, for what this class does not wrap (and for tests that
  // record deliberately invalid commands). Begins a recording if none is open.
  VkCommandBuffer commandBuffer();

 private:
  void begin();
  void track(std::span<const Binding> bindings);
  // Checks and binds a dispatch's pipeline, buffers and push constants (`arguments`: the
  // indirect arguments it reads, or null).
  void bind(const Pipeline& pipeline, std::span<const Binding> bindings,
            std::span<const std::byte> push_constants, const Buffer* arguments);
  VkDescriptorSet allocateSet(VkDescriptorSetLayout layout);

  enum class State { Idle, Recording, Submitted };

  Context& context_;
  VkCommandPool pool_ = VK_NULL_HANDLE;
  VkCommandBuffer commands_ = VK_NULL_HANDLE;
  VkQueryPool queries_ = VK_NULL_HANDLE;
  std::vector<VkDescriptorPool> descriptor_pools_;  // the last one has room, the rest are full
  State state_ = State::Idle;
  std::unordered_set<VkBuffer> written_;  // since the last barrier
  std::unordered_set<VkBuffer> read_;     // since the last barrier
  std::vector<std::string> timestamp_labels_;
  std::vector<Timing> timings_;
};

}  // namespace semap::gpu
