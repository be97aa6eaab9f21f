// `semap devices`: every Vulkan device with its type, driver and the limits semap sizes its
// kernels from, and which one semap would pick.
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>

#include "app/command.h"
#include "gpu/device_info.h"
#include "gpu/instance.h"

namespace semap::app {
namespace {

struct DevicesOptions {
  bool json = false;
  std::string device;  // selector, as --device of the other commands
};

std::string mib(uint64_t bytes) { return std::to_string(bytes / (1024 * 1024)) + " MiB"; }

const char* yesNo(bool value) { return value ? "yes" : "no"; }

int runDevices(const DevicesOptions& options) {
  gpu::Instance instance;
  const std::vector<gpu::DeviceInfo> devices = gpu::queryDevices(instance.handle());
  const std::string selector =
      options.device.empty() ? gpu::deviceSelectorFromEnvironment() : options.device;
  const gpu::DeviceInfo* picked = nullptr;
  std::string pick_error;
  try {
    picked = &gpu::chooseDevice(devices, selector);
  } catch (const std::exception& e) {
    pick_error = e.what();
  }

  if (options.json) {
    nlohmann::json out = {{"devices", nlohmann::json::array()},
                          {"selector", selector},
                          {"picked", picked != nullptr ? nlohmann::json(picked->index) : nullptr}};
    for (const auto& d : devices) out["devices"].push_back(gpu::toJson(d));
    if (!pick_error.empty()) out["error"] = pick_error;
    std::cout << out.dump(2) << "\n";
    return picked != nullptr ? kExitOk : kExitFailure;
  }

  for (const auto& d : devices) {
    const bool chosen = picked != nullptr && picked->index == d.index;
    std::cout << (chosen ? "* " : "  ") << d.index << ": " << d.name << "\n"
              << "     type " << d.type << ", Vulkan " << d.apiVersionString() << ", driver "
              << (d.driver_name.empty() ? "?" : d.driver_name) << " (" << d.driver_info << ")\n"
              << "     storage buffer range " << mib(d.max_storage_buffer_range) << ", allocation "
              << mib(d.max_memory_allocation_size) << ", device memory "
              << mib(d.device_local_bytes) << (d.unified_memory ? " (unified)" : "") << "\n"
              << "     shared memory " << d.max_compute_shared_memory / 1024 << " KiB"
              << ", workgroup " << d.max_workgroup_invocations << " invocations"
              << ", subgroup " << d.subgroup_size << " (arithmetic " << yesNo(d.subgroup_arithmetic)
              << ", ballot " << yesNo(d.subgroup_ballot) << ", shuffle "
              << yesNo(d.subgroup_shuffle) << ")\n"
              << "     float atomics: add " << yesNo(d.float_atomic_add) << ", min/max "
              << yesNo(d.float_atomic_min_max) << "; timestamps "
              << (d.timestamp_valid_bits > 0 ? "yes" : "no") << "\n";
  }
  if (picked != nullptr)
    std::cout << "semap uses device " << picked->index << " (" << picked->name << ")"
              << (selector.empty() ? "" : " for selector '" + selector + "'") << "\n";
  else
    std::cerr << "semap devices: error: " << pick_error << "\n";
  return picked != nullptr ? kExitOk : kExitFailure;
}

}  // namespace

Command addDevicesCommand(CLI::App& root) {
  auto options = std::make_shared<DevicesOptions>();
  CLI::App* app = root.add_subcommand(
      "devices", "List Vulkan devices, their limits and features, and which one semap picks");
  addVersionFlag(*app);
  app->add_flag("--json", options->json, "Print JSON instead of text");
  app->add_option("--device", options->device,
                  "Device selector to test: an index or part of the name (default: "
                  "$SEMAP_VK_DEVICE, else the best GPU, else lavapipe)");
  return {"devices", app, [options] { return runDevices(*options); }};
}

}  // namespace semap::app
