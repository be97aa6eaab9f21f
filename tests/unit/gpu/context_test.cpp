// The Vulkan context: device choice, queried limits, the environment override, and the
// pipelines cached on disk.
#include "gpu/context.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include "gpu/device_info.h"
#include "gpu/ops/scan.h"
#include "gpu/pipeline.h"
#include "shaders/scan_add_u32.h"
#include "support/gpu_fixture.h"
#include "support/temp_dir.h"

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

// Compiled pipelines are kept in the cache directory for the next Context on this device;
// a file that is not this device's (damaged, another driver's) is not handed to the driver,
// and the next save replaces it.
TEST_F(ContextTest, PipelinesAreCachedOnDiskForTheNextContext) {
  const test::TempDir dir("pipeline_cache");
  const ContextOptions options{.validation = true, .cache_dir = dir.path()};
  auto compile = [&](Context& on) {
    Pipeline pipeline(on, {"scan_add_u32", scan_add_u32, 2, sizeof(TilePush), {64, 1}});
    EXPECT_NE(pipeline.handle(), VK_NULL_HANDLE);
  };
  std::filesystem::path file;
  {
    Context first(options);
    EXPECT_EQ(first.pipelineCache().loadedBytes(), 0u);
    compile(first);
    file = first.pipelineCache().file();
    EXPECT_EQ(file.parent_path(), dir.path());
  }
  ASSERT_TRUE(std::filesystem::exists(file));
  const auto saved = std::filesystem::file_size(file);
  EXPECT_GE(saved, 32u);  // at least the header: lavapipe keeps nothing more
  {
    Context second(options);
    EXPECT_EQ(second.pipelineCache().loadedBytes(), saved);
    compile(second);
    EXPECT_TRUE(second.validationMessages().empty());
  }
  std::string bytes(static_cast<size_t>(saved), '\0');
  std::ifstream(file, std::ios::binary).read(bytes.data(), static_cast<std::streamsize>(saved));
  for (const size_t at : {size_t{8}, size_t{0}}) {  // another vendor's header; then garbage
    std::string damaged = bytes;
    damaged[at] = static_cast<char>(damaged[at] ^ 0x5a);
    std::ofstream(file, std::ios::binary) << damaged;
    Context third(options);
    EXPECT_EQ(third.pipelineCache().loadedBytes(), 0u) << at;
    compile(third);
  }
  std::string rewritten(static_cast<size_t>(saved), '\0');
  std::ifstream(file, std::ios::binary).read(rewritten.data(), static_cast<std::streamsize>(saved));
  EXPECT_EQ(rewritten, bytes);
}

TEST(ContextOptionsTest, RejectsNonPositiveTimeout) {
  EXPECT_THROW(ContextOptions{.submit_timeout_s = 0}.validate(), std::invalid_argument);
  EXPECT_THROW(ContextOptions{.submit_timeout_s = -1}.validate(), std::invalid_argument);
  EXPECT_NO_THROW(ContextOptions{}.validate());
}

}  // namespace
}  // namespace semap::gpu
