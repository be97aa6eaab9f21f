// Which Vulkan device a plain Context would take (SEMAP_VK_DEVICE or the best), found
// without keeping it: what `semap crf --device auto` decides by. Probing loads the drivers —
// lavapipe brings LLVM, some 100 ms of CPU — so the answer is kept on disk and reused while
// nothing it depends on changes: the driver manifests the Vulkan loader reads (their names,
// sizes and times), the GPU device nodes (/dev/dri, /dev/nvidia*), the loader's and semap's
// environment variables, and semap's own executable.
#pragma once

#include <filesystem>
#include <optional>
#include <string>

#include "gpu/device_info.h"

namespace semap::gpu {

struct ProbedDevice {
  std::optional<DeviceInfo> device;  // only name and type when it comes from the cache
  std::string why_none;              // when there is none
  bool from_cache = false;
};

// `cache_dir`: where the answer is kept (empty: SEMAP_CACHE_DIR, else $XDG_CACHE_HOME/semap,
// else ~/.cache/semap; none of them: no cache). A device named by SEMAP_VK_DEVICE is always
// probed, so that its absence is an error.
ProbedDevice probeDevice(const std::filesystem::path& cache_dir = {});

// Drops the cached answer (a device it names turned out unusable).
void forgetProbedDevice(const std::filesystem::path& cache_dir = {});

// What the cached answer depends on, as text (tests read it).
std::string probeKey();

}  // namespace semap::gpu
