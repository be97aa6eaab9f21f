// parallelFor and parallelSort (core/parallel.h): every index once and errors rethrown, and
// std::sort's order for any number of threads and parts.
#include "core/parallel.h"

#include <gtest/gtest.h>

#include <random>
#include <stdexcept>
#include <utility>

namespace semap {
namespace {

TEST(ParallelFor, CoversEveryIndexOnceAndRethrows) {
  std::vector<int> hits(1000, 0);
  parallelFor(
      hits.size(),
      [&](size_t b, size_t e) {
        for (size_t i = b; i < e; ++i) ++hits[i];
      },
      4);
  for (int h : hits) EXPECT_EQ(h, 1);
  EXPECT_THROW(parallelFor(
                   10, [](size_t, size_t) { throw std::runtime_error("x"); }, 3),
               std::runtime_error);
}

TEST(ParallelSort, GivesStdSortsOrder) {
  std::mt19937 rng(5);
  for (size_t n : {size_t{10}, size_t{1} << 15, size_t{200'001}})
    for (unsigned threads : {1u, 2u, 3u, 5u}) {
      std::vector<std::pair<uint64_t, uint32_t>> v(n);
      for (size_t i = 0; i < n; ++i)
        v[i] = {rng() % 1000, static_cast<uint32_t>(i)};  // ties by index
      std::vector<std::pair<uint64_t, uint32_t>> expected = v;
      std::sort(expected.begin(), expected.end());
      parallelSort(v, threads);
      ASSERT_EQ(v, expected) << n << " elements, " << threads << " threads";
    }
}

}  // namespace
}  // namespace semap
