// The device probe's cache: written on the first probe, read while its key holds, ignored
// when the key differs or the file is bad, and bypassed for a device named by SEMAP_VK_DEVICE.
#include "gpu/device_probe.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <fstream>
#include <nlohmann/json.hpp>

#include "support/temp_dir.h"

namespace semap::gpu {
namespace {

void writeJson(const std::filesystem::path& file, const nlohmann::json& json) {
  std::ofstream(file) << json.dump();
}

TEST(DeviceProbe, TheFirstProbeIsKeptAndTheNextReadsIt) {
  const test::TempDir dir("device_probe");
  const ProbedDevice first = probeDevice(dir.path());
  EXPECT_FALSE(first.from_cache);
  ASSERT_TRUE(std::filesystem::exists(dir.path() / "vulkan-device.json"));
  const ProbedDevice second = probeDevice(dir.path());
  EXPECT_TRUE(second.from_cache);
  ASSERT_EQ(first.device.has_value(), second.device.has_value());
  if (first.device) {
    EXPECT_EQ(second.device->name, first.device->name);
    EXPECT_EQ(second.device->type, first.device->type);
  } else {
    EXPECT_EQ(second.why_none, first.why_none);
  }
}

TEST(DeviceProbe, TheCacheIsTrustedOnlyUnderItsOwnKey) {
  const test::TempDir dir("device_probe_key");
  const std::filesystem::path file = dir.path() / "vulkan-device.json";
  writeJson(file,
            {{"key", probeKey()}, {"device", {{"name", "cached gpu"}, {"type", "discrete"}}}});
  const ProbedDevice cached = probeDevice(dir.path());
  ASSERT_TRUE(cached.device.has_value());
  EXPECT_TRUE(cached.from_cache);
  EXPECT_EQ(cached.device->name, "cached gpu");

  writeJson(file, {{"key", probeKey() + "another machine"},
                   {"device", {{"name", "cached gpu"}, {"type", "discrete"}}}});
  const ProbedDevice stale = probeDevice(dir.path());
  EXPECT_FALSE(stale.from_cache);
  EXPECT_TRUE(!stale.device || stale.device->name != "cached gpu");
  EXPECT_TRUE(probeDevice(dir.path()).from_cache) << "the new answer is kept";

  std::ofstream(file) << "{ not json";
  EXPECT_FALSE(probeDevice(dir.path()).from_cache);
  forgetProbedDevice(dir.path());
  EXPECT_FALSE(std::filesystem::exists(file));
}

TEST(DeviceProbe, ANamedDeviceIsAlwaysProbed) {
  const test::TempDir dir("device_probe_named");
  writeJson(dir.path() / "vulkan-device.json",
            {{"key", probeKey()}, {"device", {{"name", "cached gpu"}, {"type", "discrete"}}}});
  ::setenv("SEMAP_VK_DEVICE", "no such device anywhere", 1);
  const ProbedDevice probed = probeDevice(dir.path());
  ::unsetenv("SEMAP_VK_DEVICE");
  EXPECT_FALSE(probed.from_cache);
  EXPECT_FALSE(probed.device.has_value());
  EXPECT_FALSE(probed.why_none.empty());
}

}  // namespace
}  // namespace semap::gpu
