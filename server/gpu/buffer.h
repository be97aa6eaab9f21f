// Move-only RAII Vulkan buffer with its own memory, plus host transfers.
//
// Device buffers live in device-local memory. Where that memory is also host-visible
// (lavapipe, integrated GPUs, resizable BAR) upload/download map it directly; elsewhere they
// go through a temporary staging buffer and a copy on the queue. Callers never need to know.
#pragma once

#include <vulkan/vulkan.h>

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

namespace semap::gpu {

class Context;

enum class MemoryUsage {
  Device,   // device-local; the home of kernel data
  Staging,  // host-visible and coherent; CPU <-> GPU transfers, read-back of small results
};

class Buffer {
 public:
  Buffer() = default;
  // `name` appears in errors ("buffer 'scan.sums': ..."). Throws on failure, including a
  // size above the device's maxMemoryAllocationSize.
  Buffer(Context& context, VkDeviceSize bytes, MemoryUsage usage, std::string name = "buffer");
  ~Buffer();
  Buffer(Buffer&& other) noexcept;
  Buffer& operator=(Buffer&& other) noexcept;
  Buffer(const Buffer&) = delete;
  Buffer& operator=(const Buffer&) = delete;

  VkBuffer handle() const { return buffer_; }
  VkDeviceSize size() const { return size_; }
  const std::string& name() const { return name_; }
  bool hostVisible() const { return mapped_ != nullptr; }
  // The persistent mapping (null unless hostVisible()), for C++ paths that work on device
  // memory in place (gpu/ops/fusion_cpu.h); the caller orders its accesses with the GPU's.
  std::byte* mapped() const { return static_cast<std::byte*>(mapped_); }
  explicit operator bool() const { return buffer_ != VK_NULL_HANDLE; }

  // Copies host bytes into [offset, offset + bytes.size()). Blocks until done.
  void upload(std::span<const std::byte> bytes, VkDeviceSize offset = 0);
  // Copies [offset, offset + bytes.size()) to the host. Blocks until done; the caller must
  // have waited for any kernel that writes the buffer (Recorder::submitAndWait does).
  void download(std::span<std::byte> bytes, VkDeviceSize offset = 0) const;

  template <typename T>
  void uploadSpan(std::span<const T> values, VkDeviceSize offset = 0) {
    upload(std::as_bytes(values), offset);
  }
  template <typename T>
  void downloadSpan(std::span<T> values, VkDeviceSize offset = 0) const {
    download(std::as_writable_bytes(values), offset);
  }

 private:
  void checkRange(VkDeviceSize offset, VkDeviceSize bytes, const char* what) const;
  void release();

  Context* context_ = nullptr;
  VkBuffer buffer_ = VK_NULL_HANDLE;
  VkDeviceMemory memory_ = VK_NULL_HANDLE;
  VkDeviceSize size_ = 0;
  void* mapped_ = nullptr;  // persistent mapping when the memory is host-visible
  std::string name_;
};

// A device buffer holding `values`, rounded up to whole 32-bit words (shaders read bytes as
// words) and at least 16 bytes, so an empty vector still gives a bindable buffer.
template <typename T>
Buffer uploadBuffer(Context& context, std::span<const T> values, std::string name) {
  Buffer b(context, std::max<VkDeviceSize>(16, (values.size_bytes() + 3) / 4 * 4),
           MemoryUsage::Device, std::move(name));
  if (!values.empty()) b.upload(std::as_bytes(values));
  return b;
}
template <typename T>
Buffer uploadBuffer(Context& context, const std::vector<T>& values, std::string name) {
  return uploadBuffer(context, std::span<const T>(values), std::move(name));
}

}  // namespace semap::gpu
