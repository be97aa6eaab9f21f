#include "gpu/device_probe.h"

#include <algorithm>
#include <cstdlib>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <system_error>
#include <vector>

#include "core/atomic_file.h"
#include "core/paths.h"
#include "gpu/instance.h"

namespace semap::gpu {
namespace {

namespace fs = std::filesystem;

constexpr const char* kCacheFile = "vulkan-device.json";

std::string environment(const char* name) {
  const char* value = std::getenv(name);
  return value != nullptr ? value : "";
}

// Names, sizes and modification times of the entries of `dir` (sorted), or nothing.
void describeDirectory(const fs::path& dir, std::ostringstream& key,
                       const std::string& prefix = "") {
  std::error_code error;
  std::vector<std::string> entries;
  for (fs::directory_iterator it(dir, error), end; !error && it != end; it.increment(error)) {
    const std::string name = it->path().filename().string();
    if (!prefix.empty() && name.rfind(prefix, 0) != 0) continue;
    std::error_code e;
    const auto size = fs::is_regular_file(it->path(), e) ? fs::file_size(it->path(), e) : 0;
    const auto time = fs::last_write_time(it->path(), e).time_since_epoch().count();
    entries.push_back(name + ":" + std::to_string(size) + ":" + std::to_string(time));
  }
  std::sort(entries.begin(), entries.end());
  key << dir.string() << "[";
  for (const std::string& e : entries) key << e << ";";
  key << "]\n";
}

ProbedDevice probeNow() {
  try {
    Instance instance;
    const std::vector<DeviceInfo> devices = queryDevices(instance.handle());
    DeviceInfo chosen = chooseDevice(devices, deviceSelectorFromEnvironment());
    chosen.handle = VK_NULL_HANDLE;
    return {chosen, {}, false};
  } catch (const std::exception& error) {
    return {std::nullopt, error.what(), false};
  }
}

std::optional<ProbedDevice> readCache(const fs::path& file, const std::string& key) {
  std::ifstream in(file);
  if (!in) return std::nullopt;
  const nlohmann::json cached = nlohmann::json::parse(in, nullptr, /*allow_exceptions=*/false);
  if (!cached.is_object() || cached.value("key", "") != key) return std::nullopt;
  ProbedDevice probed;
  probed.from_cache = true;
  if (cached.contains("device") && cached["device"].is_object()) {
    DeviceInfo device;
    device.name = cached["device"].value("name", "");
    device.type = cached["device"].value("type", "");
    if (device.name.empty() || device.type.empty()) return std::nullopt;
    probed.device = device;
  } else {
    probed.why_none = cached.value("why_none", "");
  }
  return probed;
}

}  // namespace

std::string probeKey() {
  std::ostringstream key;
  for (const char* name :
       {"VK_DRIVER_FILES", "VK_ICD_FILENAMES", "VK_ADD_DRIVER_FILES", "VK_LOADER_DRIVERS_SELECT",
        "VK_LOADER_DRIVERS_DISABLE", "VK_LOADER_LAYERS_ENABLE", "SEMAP_VK_VALIDATION",
        "XDG_DATA_DIRS", "XDG_CONFIG_DIRS", "HOME"})
    key << name << "=" << environment(name) << "\n";
  std::vector<fs::path> manifests = {"/etc/vulkan/icd.d", "/usr/share/vulkan/icd.d",
                                     "/usr/local/share/vulkan/icd.d"};
  if (const std::string home = environment("HOME"); !home.empty())
    manifests.push_back(fs::path(home) / ".local/share/vulkan/icd.d");
  for (const fs::path& dir : manifests) describeDirectory(dir, key);
  describeDirectory("/dev/dri", key);
  describeDirectory("/dev", key, "nvidia");
  std::error_code error;
  const fs::path self = fs::read_symlink("/proc/self/exe", error);
  if (!error)
    key << "exe=" << self.string() << ":"
        << fs::last_write_time(self, error).time_since_epoch().count() << "\n";
  return key.str();
}

void forgetProbedDevice(const fs::path& cache_dir) {
  const fs::path dir = cacheDir(cache_dir);
  std::error_code ignored;
  if (!dir.empty()) fs::remove(dir / kCacheFile, ignored);
}

ProbedDevice probeDevice(const fs::path& cache_dir) {
  if (!deviceSelectorFromEnvironment().empty()) return probeNow();
  const fs::path dir = cacheDir(cache_dir);
  if (dir.empty()) return probeNow();
  const fs::path file = dir / kCacheFile;
  const std::string key = probeKey();
  if (std::optional<ProbedDevice> cached = readCache(file, key)) return *cached;
  ProbedDevice probed = probeNow();
  nlohmann::json entry{{"key", key}};
  if (probed.device)
    entry["device"] = {{"name", probed.device->name}, {"type", probed.device->type}};
  else
    entry["why_none"] = probed.why_none;
  try {
    fs::create_directories(dir);
    writeFileAtomically(file, entry.dump(2) + "\n");
  } catch (const std::exception&) {
    // A cache that cannot be written only costs the next run its probe.
  }
  return probed;
}

}  // namespace semap::gpu
