// The Vulkan context: device choice, queried limits, and the environment override.
#include "gpu/context.h"

#include <gtest/gtest.h>

#include <cstdlib>

#include "gpu/device_info.h"
#include "support/gpu_fixture.h"

namespace semap::gpu {
namespace {

DeviceInfo fakeDevice(uint32_t index, std::string name, std::string type) {
  DeviceInfo d;
  d.index = index;
  d.name = std::move(name);
  d.type = std::move(type);
  d.compute_queue_family = 0;
  d.api_version = VK_API_VERSION_1_3;
  return d;
}

TEST(ChooseDevice, PrefersDiscreteThenIntegratedThenCpu) {
  const std::vector<DeviceInfo> devices = {fakeDevice(0, "llvmpipe (LLVM 15)", "cpu"),
                                           fakeDevice(1, "Intel UHD", "integrated"),
                                           fakeDevice(2, "NVIDIA H100", "discrete")};
  EXPECT_EQ(chooseDevice(devices, "").index, 2u);
  EXPECT_EQ(chooseDevice({devices[0], devices[1]}, "").index, 1u);
  EXPECT_EQ(chooseDevice({devices[0]}, "").index, 0u);
}

TEST(ChooseDevice, SelectorByIndexOrCaseInsensitiveName) {
  const std::vector<DeviceInfo> devices = {fakeDevice(0, "llvmpipe (LLVM 15)", "cpu"),
                                           fakeDevice(1, "NVIDIA H100", "discrete")};
  EXPECT_EQ(chooseDevice(devices, "0").index, 0u);
  EXPECT_EQ(chooseDevice(devices, "LLVMPIPE").index, 0u);
  EXPECT_EQ(chooseDevice(devices, "nvidia").index, 1u);
}

TEST(ChooseDevice, SkipsDevicesWithoutComputeOrTooOld) {
  std::vector<DeviceInfo> devices = {fakeDevice(0, "old", "discrete"),
                                     fakeDevice(1, "nocompute", "discrete"),
                                     fakeDevice(2, "llvmpipe", "cpu")};
  devices[0].api_version = VK_API_VERSION_1_0;
  devices[1].compute_queue_family = -1;
  EXPECT_EQ(chooseDevice(devices, "").index, 2u);
}

TEST(ChooseDevice, NoMatchListsTheDevices) {
  const std::vector<DeviceInfo> devices = {fakeDevice(0, "llvmpipe (LLVM 15)", "cpu")};
  try {
    chooseDevice(devices, "radeon");
    FAIL() << "expected an error";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("radeon"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("0: llvmpipe"), std::string::npos) << e.what();
  }
  EXPECT_THROW(chooseDevice(devices, "7"), std::runtime_error);
  EXPECT_THROW(chooseDevice({}, ""), std::runtime_error);
}

class ContextTest : public test::GpuTest {};

TEST_F(ContextTest, ReportsUsableLimits) {
  const DeviceInfo& info = context().info();
  EXPECT_FALSE(info.name.empty());
  EXPECT_TRUE(context().validationEnabled());
  EXPECT_GE(info.compute_queue_family, 0);
  EXPECT_GE(info.max_storage_buffer_range, 1u << 20);
  EXPECT_GE(info.max_compute_shared_memory, 16u * 1024);  // Vulkan's required minimum
  EXPECT_GE(info.max_workgroup_invocations, 128u);
  EXPECT_GE(info.max_workgroup_count[0], 65535u);
  EXPECT_GT(info.subgroup_size, 0u);
  EXPECT_GE(info.max_memory_allocation_size, info.max_storage_buffer_range > (1u << 30)
                                                 ? uint64_t{1} << 30
                                                 : info.max_storage_buffer_range);
}

TEST_F(ContextTest, EnvironmentSelectsTheDevice) {
  const std::string name = context().info().name;
  ::setenv("SEMAP_VK_DEVICE", name.c_str(), 1);
  Context chosen;
  ::unsetenv("SEMAP_VK_DEVICE");
  EXPECT_EQ(chosen.info().name, name);

  ::setenv("SEMAP_VK_DEVICE", "no-such-device-anywhere", 1);
  EXPECT_THROW(Context{}, std::runtime_error);
  ::unsetenv("SEMAP_VK_DEVICE");
}

TEST(ContextOptionsTest, RejectsNonPositiveTimeout) {
  EXPECT_THROW(ContextOptions{.submit_timeout_s = 0}.validate(), std::invalid_argument);
  EXPECT_THROW(ContextOptions{.submit_timeout_s = -1}.validate(), std::invalid_argument);
  EXPECT_NO_THROW(ContextOptions{}.validate());
}

}  // namespace
}  // namespace semap::gpu
