// Comparing two CRF neighbour graphs (gpu/crf/crf_reference.h): what the GPU's and the CPU
// path's graphs must share with the reference's.
#pragma once

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "gpu/crf/crf_reference.h"

namespace semap::test {

// The same rows in the same order; weights and row scales within `tolerance`, relative.
inline void expectSameGraph(const gpu::crf::NeighbourGraph& actual,
                            const gpu::crf::NeighbourGraph& expected, double tolerance = 1e-5) {
  ASSERT_EQ(actual.offset, expected.offset);
  ASSERT_EQ(actual.index, expected.index);
  double worst = 0;
  for (size_t e = 0; e < expected.weight.size(); ++e)
    worst = std::max(worst, std::abs(double(actual.weight[e]) - expected.weight[e]) /
                                std::max(1e-30, double(expected.weight[e])));
  EXPECT_LT(worst, tolerance);
  ASSERT_EQ(actual.row_scale.size(), expected.row_scale.size());
  for (size_t i = 0; i < expected.row_scale.size(); ++i)
    ASSERT_NEAR(actual.row_scale[i], expected.row_scale[i], tolerance * expected.row_scale[i]);
}

}  // namespace semap::test
