#include "gpu/compute_path.h"

#include "gpu/device_info.h"

namespace semap::gpu {

bool runsOnCpu(ComputePath path, const DeviceInfo* device) {
  if (path == ComputePath::Cpu || device == nullptr) return true;
  return path == ComputePath::Auto && device->type == "cpu";
}

std::string pathDescription(ComputePath path, const DeviceInfo* device) {
  if (!runsOnCpu(path, device)) return device->name;
  if (path == ComputePath::Cpu) return "C++ on all cores (asked for)";
  if (device == nullptr) return "C++ on all cores (no usable Vulkan device)";
  return "C++ on all cores (faster than " + device->name + ", a CPU implementation of Vulkan)";
}

}  // namespace semap::gpu
