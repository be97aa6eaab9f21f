// GPU exclusive scan against the C++ reference: exact for uint32 (also when sums wrap),
// within a stated tolerance for float; lengths around every tile and chunk boundary; data
// split across several buffers, forced small and at the device's real binding limit.
#include "gpu/ops/scan.h"

#include <gtest/gtest.h>

#include <random>

#include "gpu/recorder.h"
#include "gpu/reference.h"
#include "gpu/split_array.h"
#include "support/gpu_fixture.h"

namespace semap::gpu {
namespace {

// Every test runs with both kernel variants (subgroup and shared memory).
class ScanTest : public test::GpuTest, public ::testing::WithParamInterface<KernelVariant> {
 protected:
  // Runs the GPU scan of `input` (in a SplitArray with the given chunk limit) and checks it
  // and its total against the reference, exactly.
  void expectExactScan(const std::vector<uint32_t>& input, uint64_t max_chunk_bytes = 0) {
    SplitArray data(context(), input.size(), 4, "scan.data", max_chunk_bytes);
    data.uploadSpan(std::span<const uint32_t>(input));
    Buffer total(context(), 8, MemoryUsage::Device, "scan.total");
    Recorder recorder(context());
    recorder.fill(total, 0xffffffffu);
    scan_u32_->record(recorder, data, &total, 4);
    recorder.submitAndWait();

    std::vector<uint32_t> expected = input;
    const uint32_t expected_total = reference::exclusiveScan(std::span<uint32_t>(expected));
    std::vector<uint32_t> result(input.size());
    data.downloadSpan(std::span<uint32_t>(result));
    uint32_t totals[2] = {0, 0};
    total.downloadSpan(std::span<uint32_t>(totals));
    EXPECT_EQ(totals[0], 0xffffffffu) << "wrote outside the total's slot";
    EXPECT_EQ(totals[1], expected_total) << "n = " << input.size();
    size_t mismatches = 0;
    for (size_t i = 0; i < input.size(); ++i)
      if (result[i] != expected[i] && mismatches++ < 5)
        ADD_FAILURE() << "n = " << input.size() << ", element " << i << ": " << result[i]
                      << " != " << expected[i];
    EXPECT_EQ(mismatches, 0u);
  }

  void SetUp() override {
    GpuTest::SetUp();
    if (GetParam() == KernelVariant::Subgroup && !context().info().subgroup_arithmetic) {
      // Such a device must refuse the variant; the shared-memory run covers it.
      EXPECT_THROW(ScanOp(context(), ElementType::U32, GetParam()), std::invalid_argument);
      unsupported_ = true;
      return;
    }
    scan_u32_ = std::make_unique<ScanOp>(context(), ElementType::U32, GetParam());
    ASSERT_EQ(scan_u32_->variant(), GetParam());
  }

  std::unique_ptr<ScanOp> scan_u32_;
  bool unsupported_ = false;
};

std::vector<uint32_t> randomValues(size_t n, uint32_t max_value, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_int_distribution<uint32_t> dist(0, max_value);
  std::vector<uint32_t> v(n);
  for (auto& x : v) x = dist(rng);
  return v;
}

TEST_P(ScanTest, LengthsAroundTileBoundaries) {
  if (unsupported_) return;
  const uint64_t tile = scan_u32_->shape().tile();
  const std::vector<uint64_t> lengths = {1,
                                         2,
                                         3,
                                         31,
                                         255,
                                         256,
                                         257,
                                         tile - 1,
                                         tile,
                                         tile + 1,
                                         2 * tile + 7,
                                         tile * tile - 1,
                                         tile * tile + 1,
                                         1'000'003};
  uint64_t seed = 1;
  for (uint64_t n : lengths) expectExactScan(randomValues(n, 1000, seed++));
}

TEST_P(ScanTest, WrapsModulo2To32LikeTheReference) {
  if (unsupported_) return;
  expectExactScan(randomValues(300'000, 0xffffffffu, 42));
}

TEST_P(ScanTest, ManyForcedChunksScanAsOneSequence) {
  if (unsupported_) return;
  // 64 KiB chunks: 16384 elements each, so 62 chunks and several levels of tile sums.
  expectExactScan(randomValues(1'000'000, 255, 7), 64 * 1024);
  expectExactScan(randomValues(16384 * 5, 255, 8), 64 * 1024);  // chunks exactly full
}

TEST_P(ScanTest, ArrayLargerThanOneBindingOnTheRealLimit) {
  if (unsupported_) return;
  // More elements than one storage-buffer binding may hold on this device (128 MiB on
  // lavapipe), capped at 40 M elements so the test stays quick where the limit is higher.
  const uint64_t per_binding = context().info().max_storage_buffer_range / 4;
  const uint64_t n = std::min<uint64_t>(per_binding + per_binding / 4, 40'000'000);
  const std::vector<uint32_t> input = randomValues(n, 255, 9);
  if (per_binding < n) {
    EXPECT_GE(planSplit(n, 4, context().info()).chunks(), 2u);
  }
  expectExactScan(input);
}

TEST_P(ScanTest, EmptyArrayGivesZeroTotal) {
  if (unsupported_) return;
  SplitArray data(context(), 0, 4, "empty");
  Buffer total(context(), 4, MemoryUsage::Device, "total");
  Recorder recorder(context());
  recorder.fill(total, 123u);
  scan_u32_->record(recorder, data, &total);
  recorder.submitAndWait();
  uint32_t value = 1;
  total.downloadSpan(std::span<uint32_t>(&value, 1));
  EXPECT_EQ(value, 0u);
}

TEST_P(ScanTest, RepeatedInOneRecordingReusesWorkspace) {
  if (unsupported_) return;
  // Two scans in one recording: the second sees the first's output (barriers between them).
  std::vector<uint32_t> input = randomValues(70'000, 3, 11);
  SplitArray data(context(), input.size(), 4, "twice");
  data.uploadSpan(std::span<const uint32_t>(input));
  Recorder recorder(context());
  scan_u32_->record(recorder, data);
  scan_u32_->record(recorder, data);
  recorder.submitAndWait();
  std::vector<uint32_t> expected = input;
  reference::exclusiveScan(std::span<uint32_t>(expected));
  reference::exclusiveScan(std::span<uint32_t>(expected));
  std::vector<uint32_t> result(input.size());
  data.downloadSpan(std::span<uint32_t>(result));
  EXPECT_EQ(result, expected);
}

TEST_P(ScanTest, FloatWithinToleranceOfDoubleReference) {
  if (unsupported_) return;
  ScanOp scan_f32(context(), ElementType::F32, GetParam());
  const size_t n = 1'234'567;
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<float> dist(0.f, 1.f);
  std::vector<float> input(n);
  for (auto& x : input) x = dist(rng);
  SplitArray data(context(), n, 4, "float", 1 << 20);  // 4 chunks
  data.uploadSpan(std::span<const float>(input));
  Buffer total(context(), 4, MemoryUsage::Device, "total");
  Recorder recorder(context());
  scan_f32.record(recorder, data, &total);
  recorder.submitAndWait();

  std::vector<float> expected = input;
  const double expected_total = reference::exclusiveScan(std::span<float>(expected));
  std::vector<float> result(n);
  data.downloadSpan(std::span<float>(result));
  float gpu_total = 0;
  total.downloadSpan(std::span<float>(&gpu_total, 1));
  // Each prefix is a float sum of up to n terms in tree order: allow 1e-5 of the total.
  const double tolerance = 1e-5 * expected_total;
  double max_error = 0;
  for (size_t i = 0; i < n; ++i)
    max_error = std::max(max_error, std::abs(double(result[i]) - double(expected[i])));
  EXPECT_LE(max_error, tolerance);
  EXPECT_NEAR(gpu_total, expected_total, tolerance);
}

}  // namespace
}  // namespace semap::gpu

namespace semap::gpu {
namespace {
INSTANTIATE_TEST_SUITE_P(Variants, ScanTest, ::testing::ValuesIn(test::kAllVariants),
                         test::variantName);
}  // namespace
}  // namespace semap::gpu
