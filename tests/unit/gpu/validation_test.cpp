// The validation layer is on in tests and its messages fail them (see GpuTest). Here a
// deliberately wrong use shows that the check works, and the Recorder's own checks refuse
// what would be undefined behaviour before it reaches the driver.
#include <gtest/gtest.h>

#include "gpu/buffer.h"
#include "gpu/ops/scan.h"
#include "gpu/pipeline.h"
#include "gpu/recorder.h"
#include "gpu/split_array.h"
#include "shaders/scan_add_u32.h"
#include "support/gpu_fixture.h"

namespace semap::gpu {
namespace {

class ValidationTest : public test::GpuTest {};

TEST_F(ValidationTest, OutOfRangeDispatchIsReportedByTheLayer) {
  Recorder recorder(context());
  const uint32_t too_many = context().info().max_workgroup_count[0] + 1;
  vkCmdDispatch(recorder.commandBuffer(), too_many, 1, 1);  // bypasses the Recorder's checks
  const std::vector<std::string> messages = context().validationMessages();
  ASSERT_FALSE(messages.empty()) << "the validation layer did not report the bad dispatch";
  bool names_group_count = false;
  for (const auto& m : messages) names_group_count |= m.find("groupCountX") != std::string::npos;
  EXPECT_TRUE(names_group_count) << messages.front();
  context().clearValidationMessages();  // expected messages; TearDown checks for others
}

TEST_F(ValidationTest, RecorderRefusesBadDispatchesItself) {
  const DeviceInfo& device = context().info();
  Pipeline pipeline(context(), {"scan_add_u32", scan_add_u32, 2, sizeof(TilePush), {64, 1}});
  Buffer data(context(), 1024, MemoryUsage::Device, "data");
  Buffer offsets(context(), 16, MemoryUsage::Device, "offsets");
  const TilePush push{256, 0, 4};
  Recorder recorder(context());
  EXPECT_NO_THROW(recorder.dispatch(pipeline, {readWrite(data), read(offsets)}, push, Grid{4}));
  // Too many workgroups on an axis.
  EXPECT_THROW(recorder.dispatch(pipeline, {readWrite(data), read(offsets)}, push,
                                 Grid{device.max_workgroup_count[0] + 1}),
               std::invalid_argument);
  EXPECT_THROW(
      Grid::linear(uint64_t{device.max_workgroup_count[0]} * device.max_workgroup_count[1] + 1,
                   device),
      std::invalid_argument);
  // Wrong number of bindings, wrong push-constant size.
  EXPECT_THROW(recorder.dispatch(pipeline, {readWrite(data)}, push, Grid{1}),
               std::invalid_argument);
  EXPECT_THROW(recorder.dispatch(pipeline, {readWrite(data), read(offsets)}, uint32_t{1}, Grid{1}),
               std::invalid_argument);
  // A binding range past the end of its buffer, and a misaligned offset.
  EXPECT_THROW(
      recorder.dispatch(pipeline, {readWrite(data, 512, 1024), read(offsets)}, push, Grid{1}),
      std::invalid_argument);
  if (device.min_storage_buffer_offset_alignment > 1) {
    EXPECT_THROW(recorder.dispatch(pipeline, {readWrite(data, 1), read(offsets)}, push, Grid{1}),
                 std::invalid_argument);
  }
  recorder.submitAndWait();  // the one good dispatch runs
  EXPECT_TRUE(context().validationMessages().empty());
}

TEST_F(ValidationTest, CleanWorkProducesNoMessages) {
  ScanOp scan(context(), ElementType::U32);
  SplitArray data(context(), 100'000, 4, "data", 64 * 1024);
  std::vector<uint32_t> ones(100'000, 1);
  data.uploadSpan(std::span<const uint32_t>(ones));
  Recorder recorder(context());
  scan.record(recorder, data);
  recorder.submitAndWait();
  EXPECT_TRUE(context().validationMessages().empty());
}

}  // namespace
}  // namespace semap::gpu
