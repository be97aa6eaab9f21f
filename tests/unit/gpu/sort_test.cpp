// The GPU bitonic sort against std::sort: lengths around the tile and the stages that leave
// shared memory, keys with many ties (the value breaks them), keys in both words, padding
// kept last.
#include "gpu/ops/sort.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <random>

#include "gpu/buffer.h"
#include "gpu/recorder.h"
#include "support/gpu_fixture.h"

namespace semap::gpu {
namespace {

using Record = std::array<uint32_t, 4>;

class SortTest : public test::GpuTest {
 protected:
  // Sorts `records` on the GPU and checks them against std::sort on (x, y, z).
  void expectSorted(std::vector<Record> records) {
    SortOp sort(context());
    const uint64_t length = sort.sortedLength(records.size());
    ASSERT_GE(length, records.size());
    std::vector<Record> padded = records;
    padded.resize(length, Record{kSortPadding, kSortPadding, kSortPadding, kSortPadding});
    const Buffer buffer = uploadBuffer(context(), padded, "sort.records");
    Recorder recorder(context());
    sort.record(recorder, buffer, length);
    recorder.submitAndWait();
    std::vector<Record> result(length);
    buffer.downloadSpan(std::span<Record>(result));
    std::sort(records.begin(), records.end(), [](const Record& a, const Record& b) {
      return std::tie(a[0], a[1], a[2]) < std::tie(b[0], b[1], b[2]);
    });
    size_t mismatches = 0;
    for (size_t i = 0; i < records.size(); ++i)
      if ((result[i][0] != records[i][0] || result[i][1] != records[i][1] ||
           result[i][2] != records[i][2]) &&
          mismatches++ < 5)
        ADD_FAILURE() << "n = " << records.size() << ", record " << i << ": value " << result[i][2]
                      << " instead of " << records[i][2];
    EXPECT_EQ(mismatches, 0u);
    for (size_t i = records.size(); i < length; ++i)
      ASSERT_EQ(result[i][2], kSortPadding) << "padding moved in at " << i;
  }

  static std::vector<Record> randomRecords(size_t n, uint32_t key_range, unsigned seed) {
    std::mt19937 rng(seed);
    std::uniform_int_distribution<uint32_t> key(0, key_range - 1), any;
    std::vector<Record> records(n);
    for (size_t i = 0; i < n; ++i)
      records[i] = {key(rng), key_range > 1000 ? any(rng) : key(rng), static_cast<uint32_t>(i), 0};
    return records;
  }
};

TEST_F(SortTest, SortsAroundEveryStageBoundary) {
  for (size_t n : {0, 1, 2, 3, 255, 511, 512, 513, 1023, 1024, 1025, 4097, 70'000})
    expectSorted(randomRecords(n, 1u << 20, static_cast<unsigned>(n)));
}

TEST_F(SortTest, TiesAreBrokenByTheValue) {
  // Four keys over 20 000 records: the sort by key alone would be unstable.
  expectSorted(randomRecords(20'000, 4, 3));
}

TEST_F(SortTest, OrdersByTheHighWordFirst) {
  std::vector<Record> records;
  for (uint32_t i = 0; i < 3000; ++i) records.push_back({i % 7, 0xffffffffu - i, i, 0});
  expectSorted(records);
}

TEST_F(SortTest, RefusesALengthThatIsNotASortedLength) {
  SortOp sort(context());
  const Buffer buffer(context(), 16 * 4096, MemoryUsage::Device, "sort.records");
  Recorder recorder(context());
  EXPECT_THROW(sort.record(recorder, buffer, 3000), std::invalid_argument);
  EXPECT_THROW(sort.record(recorder, buffer, 8192), std::invalid_argument);  // past the buffer
}

}  // namespace
}  // namespace semap::gpu
