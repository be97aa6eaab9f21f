#include "gpu/buffer.h"

#include <cstring>
#include <stdexcept>
#include <utility>

#include "gpu/context.h"
#include "gpu/vk_check.h"

namespace semap::gpu {
namespace {

constexpr VkBufferUsageFlags kUsage =
    VK_BUFFER_USAGE_STORAGE_BUFFER_BIT | VK_BUFFER_USAGE_TRANSFER_SRC_BIT |
    VK_BUFFER_USAGE_TRANSFER_DST_BIT | VK_BUFFER_USAGE_INDIRECT_BUFFER_BIT;
constexpr VkMemoryPropertyFlags kHostAccess =
    VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT | VK_MEMORY_PROPERTY_HOST_COHERENT_BIT;

}  // namespace

Buffer::Buffer(Context& context, VkDeviceSize bytes, MemoryUsage usage, std::string name)
    : context_(&context), size_(bytes), name_(std::move(name)) {
  const DeviceInfo& info = context.info();
  if (bytes == 0) throw std::invalid_argument("buffer '" + name_ + "': size 0");
  if (info.max_memory_allocation_size != 0 && bytes > info.max_memory_allocation_size)
    throw std::invalid_argument("buffer '" + name_ + "': " + std::to_string(bytes) +
                                " bytes exceeds the device's maxMemoryAllocationSize " +
                                std::to_string(info.max_memory_allocation_size));

  VkBufferCreateInfo create{VK_STRUCTURE_TYPE_BUFFER_CREATE_INFO};
  create.size = bytes;
  create.usage = kUsage;
  create.sharingMode = VK_SHARING_MODE_EXCLUSIVE;
  check(vkCreateBuffer(context.device(), &create, nullptr, &buffer_),
        "vkCreateBuffer '" + name_ + "'");

  VkMemoryRequirements requirements{};
  vkGetBufferMemoryRequirements(context.device(), buffer_, &requirements);
  int type = -1;
  if (usage == MemoryUsage::Device) {
    // Host access to device memory is a win where memory is shared (CPU devices, integrated
    // GPUs) and a loss on discrete cards, where host reads of VRAM are uncached.
    const VkMemoryPropertyFlags preferred = info.type == "discrete" ? 0 : kHostAccess;
    type = context.findMemoryType(requirements.memoryTypeBits, VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT,
                                  preferred);
    if (type < 0) type = context.findMemoryType(requirements.memoryTypeBits, 0);
  } else {
    type = context.findMemoryType(requirements.memoryTypeBits, kHostAccess,
                                  VK_MEMORY_PROPERTY_HOST_CACHED_BIT);
  }
  if (type < 0) {
    release();
    throw std::runtime_error("buffer '" + name_ + "': no suitable memory type");
  }

  VkMemoryAllocateInfo allocate{VK_STRUCTURE_TYPE_MEMORY_ALLOCATE_INFO};
  allocate.allocationSize = requirements.size;
  allocate.memoryTypeIndex = static_cast<uint32_t>(type);
  VkResult result = vkAllocateMemory(context.device(), &allocate, nullptr, &memory_);
  if (result == VK_SUCCESS) result = vkBindBufferMemory(context.device(), buffer_, memory_, 0);
  const VkMemoryPropertyFlags flags = context.memoryTypeFlags(static_cast<uint32_t>(type));
  if (result == VK_SUCCESS && (flags & kHostAccess) == kHostAccess)
    result = vkMapMemory(context.device(), memory_, 0, VK_WHOLE_SIZE, 0, &mapped_);
  if (result != VK_SUCCESS) {
    release();
    throw VulkanError("allocating " + std::to_string(bytes) + " bytes for buffer '" + name_ + "'",
                      result);
  }
}

Buffer::~Buffer() { release(); }

Buffer::Buffer(Buffer&& other) noexcept
    : context_(std::exchange(other.context_, nullptr)),
      buffer_(std::exchange(other.buffer_, VK_NULL_HANDLE)),
      memory_(std::exchange(other.memory_, VK_NULL_HANDLE)),
      size_(std::exchange(other.size_, 0)),
      mapped_(std::exchange(other.mapped_, nullptr)),
      name_(std::move(other.name_)) {}

Buffer& Buffer::operator=(Buffer&& other) noexcept {
  if (this != &other) {
    release();
    context_ = std::exchange(other.context_, nullptr);
    buffer_ = std::exchange(other.buffer_, VK_NULL_HANDLE);
    memory_ = std::exchange(other.memory_, VK_NULL_HANDLE);
    size_ = std::exchange(other.size_, 0);
    mapped_ = std::exchange(other.mapped_, nullptr);
    name_ = std::move(other.name_);
  }
  return *this;
}

void Buffer::release() {
  if (context_ == nullptr) return;
  const VkDevice device = context_->device();
  if (buffer_ != VK_NULL_HANDLE) vkDestroyBuffer(device, buffer_, nullptr);
  if (memory_ != VK_NULL_HANDLE) vkFreeMemory(device, memory_, nullptr);  // also unmaps
  buffer_ = VK_NULL_HANDLE;
  memory_ = VK_NULL_HANDLE;
  mapped_ = nullptr;
}

void Buffer::checkRange(VkDeviceSize offset, VkDeviceSize bytes, const char* what) const {
  if (buffer_ == VK_NULL_HANDLE) throw std::logic_error(std::string(what) + " on an empty buffer");
  if (offset > size_ || bytes > size_ - offset)
    throw std::out_of_range(std::string(what) + " of buffer '" + name_ + "': bytes [" +
                            std::to_string(offset) + ", " + std::to_string(offset + bytes) +
                            ") outside its " + std::to_string(size_) + " bytes");
}

void Buffer::upload(std::span<const std::byte> bytes, VkDeviceSize offset) {
  checkRange(offset, bytes.size(), "upload");
  if (bytes.empty()) return;
  if (mapped_ != nullptr) {
    std::memcpy(static_cast<std::byte*>(mapped_) + offset, bytes.data(), bytes.size());
    return;
  }
  Buffer staging(*context_, bytes.size(), MemoryUsage::Staging, name_ + ".staging");
  std::memcpy(staging.mapped_, bytes.data(), bytes.size());
  context_->runOneShot([&](VkCommandBuffer commands) {
    const VkBufferCopy region{0, offset, bytes.size()};
    vkCmdCopyBuffer(commands, staging.handle(), buffer_, 1, &region);
  });
}

void Buffer::download(std::span<std::byte> bytes, VkDeviceSize offset) const {
  checkRange(offset, bytes.size(), "download");
  if (bytes.empty()) return;
  if (mapped_ != nullptr) {
    std::memcpy(bytes.data(), static_cast<const std::byte*>(mapped_) + offset, bytes.size());
    return;
  }
  Buffer staging(*context_, bytes.size(), MemoryUsage::Staging, name_ + ".staging");
  context_->runOneShot([&](VkCommandBuffer commands) {
    const VkBufferCopy region{offset, 0, bytes.size()};
    vkCmdCopyBuffer(commands, buffer_, staging.handle(), 1, &region);
  });
  std::memcpy(bytes.data(), staging.mapped_, bytes.size());
}

}  // namespace semap::gpu
