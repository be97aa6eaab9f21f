// Stage latencies: nearest-rank percentiles, mean and the report's fields.
#include "core/latency.h"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

namespace semap {
namespace {

TEST(LatencySamples, NearestRankPercentiles) {
  LatencySamples s;
  EXPECT_EQ(s.percentile(50), 0.0);
  EXPECT_EQ(s.mean(), 0.0);
  for (int v = 100; v >= 1; --v) s.add(v);  // 1..100 ms, in no particular order
  EXPECT_EQ(s.count(), 100u);
  EXPECT_DOUBLE_EQ(s.mean(), 50.5);
  EXPECT_EQ(s.percentile(0), 1.0);
  EXPECT_EQ(s.percentile(50), 50.0);
  EXPECT_EQ(s.percentile(90), 90.0);
  EXPECT_EQ(s.percentile(99), 99.0);
  EXPECT_EQ(s.percentile(99.5), 100.0);
  EXPECT_EQ(s.percentile(100), 100.0);
  EXPECT_THROW(s.percentile(101), std::invalid_argument);
  EXPECT_THROW(s.percentile(-1), std::invalid_argument);
  const nlohmann::json j = s.toJson();
  EXPECT_EQ(j.at("count"), 100);
  EXPECT_EQ(j.at("p90_ms"), 90.0);
  EXPECT_EQ(j.at("max_ms"), 100.0);
}

TEST(LatencySamples, OneSampleIsEveryPercentile) {
  LatencySamples s;
  s.add(7.5);
  for (double p : {0.0, 50.0, 99.0, 100.0}) EXPECT_EQ(s.percentile(p), 7.5);
}

}  // namespace
}  // namespace semap
