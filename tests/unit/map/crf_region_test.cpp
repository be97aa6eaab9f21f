// The changed region of a periodic CRF run, against brute force on random clouds: every
// point within one reach of a new point is replaced, every point within one reach of a
// replaced point is in the run, nothing beyond 3 sqrt(3) reaches is, and points without a
// pose never are.
#include "map/crf_region.h"

#include <gtest/gtest.h>

#include <random>

namespace semap::map {
namespace {

double distanceToSet(const std::vector<Eigen::Vector4f>& world, size_t i,
                     const std::vector<size_t>& set) {
  double best = 1e30;
  for (size_t j : set) best = std::min<double>(best, (world[i] - world[j]).head<3>().norm());
  return best;
}

TEST(CrfRegion, CoversTheNewPointsNeighbourhoodsAndNoMore) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> u(-5.f, 5.f);
  const double reach = 0.7;
  for (const uint64_t first_new : {1500u, 1999u}) {
    std::vector<Eigen::Vector4f> world;
    for (int i = 0; i < 2000; ++i)
      world.emplace_back(u(rng), u(rng), 0.2f * u(rng), i % 97 == 0 ? 0.f : 1.f);
    const CrfRegion region = changedRegion(world, first_new, reach);
    ASSERT_EQ(region.points.size(), region.replace.size());
    ASSERT_TRUE(std::is_sorted(region.points.begin(), region.points.end()));
    std::vector<size_t> fresh, replaced;
    for (size_t i = first_new; i < world.size(); ++i)
      if (world[i].w() != 0.f) fresh.push_back(i);
    std::vector<int> role(world.size(), 0);  // 0 out, 1 context, 2 replaced
    for (size_t k = 0; k < region.points.size(); ++k) {
      role[region.points[k]] = region.replace[k] ? 2 : 1;
      if (region.replace[k]) replaced.push_back(region.points[k]);
    }
    for (size_t i = 0; i < world.size(); ++i) {
      if (world[i].w() == 0.f) {
        EXPECT_EQ(role[i], 0) << "point " << i << " has no pose";
        continue;
      }
      const double to_new = distanceToSet(world, i, fresh);
      if (i >= first_new || to_new <= reach) {
        EXPECT_EQ(role[i], 2) << i;
      }
      if (distanceToSet(world, i, replaced) <= reach) {
        EXPECT_GE(role[i], 1) << i;
      }
      if (to_new > 3 * std::sqrt(3.0) * reach) {
        EXPECT_EQ(role[i], 0) << i;
      }
    }
    if (first_new == 1999) {  // one new point: a small part of the map
      EXPECT_LT(region.points.size(), world.size() / 4);
    }
  }
}

TEST(CrfRegion, BadReachesAndHugeMapsAreRefused) {
  const std::vector<Eigen::Vector4f> world = {{0, 0, 0, 1}, {1e9f, 0, 0, 1}};
  EXPECT_THROW(changedRegion(world, 1, 0.0), std::invalid_argument);
  EXPECT_THROW(changedRegion(world, 1, std::nan("")), std::invalid_argument);
  EXPECT_THROW(changedRegion(world, 1, 1.0), std::invalid_argument);         // 2^20 cells exceeded
  EXPECT_EQ(changedRegion(world, 1, 1e4).points, std::vector<uint32_t>{1});  // 10^5 cells apart
}

}  // namespace
}  // namespace semap::map
