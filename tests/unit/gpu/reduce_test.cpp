// GPU reductions against the C++ reference: exact for uint32 and for float min/max, within
// a stated tolerance for float sums; single and many chunks; the identity of empty input.
#include "gpu/ops/reduce.h"

#include <gtest/gtest.h>

#include <bit>
#include <limits>
#include <random>

#include "gpu/recorder.h"
#include "gpu/reference.h"
#include "gpu/split_array.h"
#include "support/gpu_fixture.h"

namespace semap::gpu {
namespace {

using Kind = ReduceOp::Kind;

// Every test runs with both kernel variants (subgroup and shared memory).
class ReduceTest : public test::GpuTest, public ::testing::WithParamInterface<KernelVariant> {
 protected:
  void SetUp() override {
    GpuTest::SetUp();
    unsupported_ = GetParam() == KernelVariant::Subgroup && !context().info().subgroup_arithmetic;
    if (unsupported_) {  // such a device must refuse the variant; the other run covers it
      EXPECT_THROW(ReduceOp(context(), ElementType::U32, Kind::Sum, GetParam()),
                   std::invalid_argument);
    }
  }
  ReduceOp op(ElementType type, Kind kind) { return ReduceOp(context(), type, kind, GetParam()); }
  bool unsupported_ = false;

  template <typename T>
  T runReduce(ReduceOp& op, const std::vector<T>& input, uint64_t max_chunk_bytes = 0) {
    SplitArray data(context(), input.size(), 4, "reduce.data", max_chunk_bytes);
    if (!input.empty()) data.uploadSpan(std::span<const T>(input));
    Buffer result(context(), 4, MemoryUsage::Staging, "reduce.result");
    Recorder recorder(context());
    op.record(recorder, data, result);
    recorder.submitAndWait();
    T value{};
    result.downloadSpan(std::span<T>(&value, 1));
    return value;
  }
};

std::vector<uint32_t> randomU32(size_t n, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::vector<uint32_t> v(n);
  for (auto& x : v) x = static_cast<uint32_t>(rng());
  return v;
}

TEST_P(ReduceTest, Uint32ExactForAllKindsAndLengths) {
  if (unsupported_) return;
  for (Kind kind : {Kind::Sum, Kind::Min, Kind::Max}) {
    ReduceOp op = this->op(ElementType::U32, kind);
    const uint64_t tile = op.shape().tile();
    for (uint64_t n :
         {uint64_t{1}, uint64_t{5}, tile - 1, tile, tile + 1, 3 * tile + 11, uint64_t{2'500'001}}) {
      const std::vector<uint32_t> input = randomU32(n, n * 3 + static_cast<uint32_t>(kind));
      EXPECT_EQ(runReduce(op, input), reference::reduce(std::span<const uint32_t>(input), kind))
          << "kind " << static_cast<int>(kind) << ", n = " << n;
    }
  }
}

TEST_P(ReduceTest, ManyForcedChunks) {
  if (unsupported_) return;
  ReduceOp sum = op(ElementType::U32, Kind::Sum);
  ReduceOp max = op(ElementType::U32, Kind::Max);
  std::vector<uint32_t> input = randomU32(1'000'000, 99);
  input[999'999] = 0xffffffffu;  // the maximum sits in the last, partial chunk
  EXPECT_EQ(runReduce(sum, input, 64 * 1024),
            reference::reduce(std::span<const uint32_t>(input), Kind::Sum));
  EXPECT_EQ(runReduce(max, input, 64 * 1024), 0xffffffffu);
}

TEST_P(ReduceTest, FloatMinMaxExactSumWithinTolerance) {
  if (unsupported_) return;
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<float> dist(-1.f, 1.f);
  std::vector<float> input(1'000'001);
  for (auto& x : input) x = dist(rng);
  ReduceOp min = op(ElementType::F32, Kind::Min);
  ReduceOp max = op(ElementType::F32, Kind::Max);
  ReduceOp sum = op(ElementType::F32, Kind::Sum);
  const std::span<const float> view(input);
  EXPECT_EQ(runReduce(min, input), reference::reduce(view, Kind::Min));
  EXPECT_EQ(runReduce(max, input), reference::reduce(view, Kind::Max));
  double magnitude = 0;
  for (float x : input) magnitude += std::abs(x);
  // Tree-order float sum of 1 M terms against a double sum: 1e-6 of the sum of magnitudes.
  EXPECT_NEAR(runReduce(sum, input), reference::reduce(view, Kind::Sum), 1e-6 * magnitude);
}

TEST_P(ReduceTest, EmptyInputGivesTheIdentity) {
  if (unsupported_) return;
  ReduceOp min_u = op(ElementType::U32, Kind::Min);
  ReduceOp min_f = op(ElementType::F32, Kind::Min);
  ReduceOp sum_u = op(ElementType::U32, Kind::Sum);
  EXPECT_EQ(runReduce(min_u, std::vector<uint32_t>{}), 0xffffffffu);
  EXPECT_EQ(runReduce(min_f, std::vector<float>{}), std::numeric_limits<float>::infinity());
  EXPECT_EQ(runReduce(sum_u, std::vector<uint32_t>{}), 0u);
}

}  // namespace
}  // namespace semap::gpu

namespace semap::gpu {
namespace {
INSTANTIATE_TEST_SUITE_P(Variants, ReduceTest, ::testing::ValuesIn(test::kAllVariants),
                         test::variantName);
}  // namespace
}  // namespace semap::gpu
