// Buffers: transfers in both memory kinds, range checks, move semantics.
#include "gpu/buffer.h"

#include <gtest/gtest.h>

#include <numeric>

#include "gpu/recorder.h"
#include "support/gpu_fixture.h"

namespace semap::gpu {
namespace {

class BufferTest : public test::GpuTest {};

TEST_F(BufferTest, RoundTripsBothMemoryKinds) {
  for (MemoryUsage usage : {MemoryUsage::Device, MemoryUsage::Staging}) {
    Buffer buffer(context(), 4096, usage, "roundtrip");
    std::vector<uint32_t> in(1024);
    std::iota(in.begin(), in.end(), 7u);
    buffer.uploadSpan(std::span<const uint32_t>(in));
    std::vector<uint32_t> out(1024, 0);
    buffer.downloadSpan(std::span<uint32_t>(out));
    EXPECT_EQ(in, out);

    // Partial transfer at an offset.
    const uint32_t word = 0xdeadbeef;
    buffer.uploadSpan(std::span<const uint32_t>(&word, 1), 400);
    uint32_t back = 0;
    buffer.downloadSpan(std::span<uint32_t>(&back, 1), 400);
    EXPECT_EQ(back, word);
  }
}

TEST_F(BufferTest, RejectsTransfersOutsideTheBuffer) {
  Buffer buffer(context(), 64, MemoryUsage::Device, "small");
  std::vector<std::byte> bytes(65);
  EXPECT_THROW(buffer.upload(bytes), std::out_of_range);
  EXPECT_THROW(buffer.download(std::span<std::byte>(bytes).first(8), 60), std::out_of_range);
  EXPECT_THROW(buffer.upload(std::span<const std::byte>(bytes).first(1), 64), std::out_of_range);
}

TEST_F(BufferTest, RejectsZeroAndOversizedAllocations) {
  EXPECT_THROW(Buffer(context(), 0, MemoryUsage::Device), std::invalid_argument);
  const uint64_t too_big = context().info().max_memory_allocation_size + 1;
  EXPECT_THROW(Buffer(context(), too_big, MemoryUsage::Device), std::invalid_argument);
}

TEST_F(BufferTest, MovesOwnership) {
  Buffer a(context(), 16, MemoryUsage::Device, "a");
  const VkBuffer handle = a.handle();
  Buffer b(std::move(a));
  EXPECT_FALSE(a);  // NOLINT(bugprone-use-after-move): the moved-from state is the contract
  EXPECT_EQ(b.handle(), handle);
  Buffer c;
  c = std::move(b);
  EXPECT_EQ(c.handle(), handle);
  EXPECT_EQ(c.size(), 16u);
}

TEST_F(BufferTest, RecorderFillAndCopy) {
  Buffer a(context(), 256, MemoryUsage::Device, "a");
  Buffer b(context(), 256, MemoryUsage::Device, "b");
  Recorder recorder(context());
  recorder.fill(a, 0x01020304u);
  recorder.copy(a, 0, b, 128, 128);  // needs the fill's write to be visible: a barrier
  recorder.fill(b, 0u, 0, 128);
  recorder.submitAndWait();
  std::vector<uint32_t> out(64);
  b.downloadSpan(std::span<uint32_t>(out));
  for (size_t i = 0; i < 64; ++i) EXPECT_EQ(out[i], i < 32 ? 0u : 0x01020304u) << i;
  EXPECT_THROW(recorder.copy(a, 200, b, 0, 100), std::invalid_argument);
  EXPECT_THROW(recorder.fill(a, 0, 2, 4), std::invalid_argument);
}

TEST_F(BufferTest, TimestampsMeasureDeviceTime) {
  if (context().info().timestamp_valid_bits == 0) GTEST_FAIL() << "device has no timestamps";
  Buffer a(context(), 64 << 20, MemoryUsage::Device, "a");
  Recorder recorder(context());
  recorder.timestamp("start");
  recorder.fill(a, 1u);
  recorder.timestamp("fill");
  recorder.submitAndWait();
  ASSERT_EQ(recorder.timings().size(), 1u);
  EXPECT_EQ(recorder.timings()[0].label, "fill");
  EXPECT_GT(recorder.timings()[0].ms, 0.0);
  EXPECT_DOUBLE_EQ(recorder.totalMs(), recorder.timings()[0].ms);
}

}  // namespace
}  // namespace semap::gpu
