// SplitArray: chunk planning against device limits, and transfers across chunks.
#include "gpu/split_array.h"

#include <gtest/gtest.h>

#include <numeric>

#include "support/gpu_fixture.h"

namespace semap::gpu {
namespace {

DeviceInfo limits(uint64_t range, uint64_t allocation) {
  DeviceInfo d;
  d.max_storage_buffer_range = range;
  d.max_memory_allocation_size = allocation;
  return d;
}

TEST(PlanSplit, ChunksFitTheSmallestLimitInWholeGranules) {
  const DeviceInfo lavapipe = limits(128ull << 20, 2ull << 30);
  const SplitLayout layout = planSplit(50'000'000, 4, lavapipe);
  EXPECT_EQ(layout.chunk_elements % kSplitGranularity, 0u);
  EXPECT_LE(layout.chunk_elements * 4, 128ull << 20);
  EXPECT_EQ(layout.chunk_elements, (128ull << 20) / 4);  // 128 MiB is a whole number of granules
  EXPECT_EQ(layout.chunks(), 2u);
  EXPECT_EQ(layout.chunkCount(0) + layout.chunkCount(1), 50'000'000u);
  EXPECT_EQ(layout.chunkBegin(1), layout.chunk_elements);

  const SplitLayout small_alloc = planSplit(1000, 4, limits(128ull << 20, 100'000));
  EXPECT_LE(small_alloc.chunk_elements * 4, 100'000u);
  EXPECT_GT(small_alloc.chunk_elements, 0u);
  EXPECT_EQ(small_alloc.chunk_elements % kSplitGranularity, 0u);

  const SplitLayout forced = planSplit(40'000, 4, lavapipe, 64 * 1024);
  EXPECT_EQ(forced.chunk_elements, 16384u);
  EXPECT_EQ(forced.chunks(), 3u);
  EXPECT_EQ(forced.chunkCount(2), 40'000u - 32768u);
}

TEST(PlanSplit, NeverMoreThan32BitIndicesPerChunk) {
  const SplitLayout huge =
      planSplit(uint64_t{1} << 34, 1, limits(uint64_t{1} << 40, uint64_t{1} << 40));
  EXPECT_LE(huge.chunk_elements, 0xffffffffull);
  EXPECT_EQ(huge.chunk_elements % kSplitGranularity, 0u);
}

TEST(PlanSplit, RejectsImpossibleLayouts) {
  EXPECT_THROW(planSplit(10, 0, limits(1 << 20, 1 << 20)), std::invalid_argument);
  EXPECT_THROW(planSplit(10, 4, limits(1 << 20, 1 << 20), 32 * 1024), std::invalid_argument);
  EXPECT_EQ(planSplit(0, 4, limits(1 << 20, 1 << 20)).chunks(), 0u);
}

class SplitArrayTest : public test::GpuTest {};

TEST_F(SplitArrayTest, RoundTripsAcrossChunks) {
  const uint64_t n = 3 * 16384 + 17;
  SplitArray array(context(), n, 4, "split", 64 * 1024);
  ASSERT_EQ(array.chunks(), 4u);
  std::vector<uint32_t> in(n);
  std::iota(in.begin(), in.end(), 1u);
  array.uploadSpan(std::span<const uint32_t>(in));
  std::vector<uint32_t> out(n);
  array.downloadSpan(std::span<uint32_t>(out));
  EXPECT_EQ(in, out);
  // The last element lives at the start of the last chunk's tail.
  uint32_t last = 0;
  array.chunk(3).downloadSpan(std::span<uint32_t>(&last, 1), 16 * 4);
  EXPECT_EQ(last, n);
  std::vector<uint32_t> wrong(n - 1);
  EXPECT_THROW(array.uploadSpan(std::span<const uint32_t>(wrong)), std::invalid_argument);
}

}  // namespace
}  // namespace semap::gpu
