// The changed region found on the device against changedRegion, exactly: random clouds in
// several blocks, points without a pose left out, no new point, every point new, and the
// same error for a map too wide for the keys.
#include "map/crf_region_device.h"

#include <gtest/gtest.h>

#include <random>

#include "map/crf_region.h"
#include "support/gpu_fixture.h"

namespace semap::map {
namespace {

class CrfRegionDeviceTest : public test::GpuTest {
 protected:
  // The region on the device for `world` in blocks of `block` points, as host vectors.
  CrfRegion onDevice(const std::vector<Eigen::Vector4f>& world, uint64_t first_new, double reach,
                     uint32_t block) {
    std::vector<gpu::Buffer> buffers;
    std::vector<WorldBlock> blocks;
    for (size_t first = 0; first < world.size(); first += block) {
      const size_t count = std::min<size_t>(block, world.size() - first);
      buffers.push_back(
          gpu::uploadBuffer(context(),
                            std::vector<Eigen::Vector4f>(world.begin() + long(first),
                                                         world.begin() + long(first + count)),
                            "test.world"));
    }
    for (size_t b = 0; b < buffers.size(); ++b)
      blocks.push_back({&buffers[b], b * block,
                        static_cast<uint32_t>(std::min<size_t>(block, world.size() - b * block))});
    std::vector<uint32_t> candidates;
    for (size_t i = 0; i < world.size(); ++i)
      if (world[i].w() != 0.f) candidates.push_back(static_cast<uint32_t>(i));
    CrfRegionFinder finder(context());
    const DeviceRegion found = finder.find(candidates, first_new, reach, blocks);
    CrfRegion region;
    region.points.resize(found.points);
    std::vector<uint32_t> replace(found.points);
    if (found.points > 0) {
      found.members.downloadSpan(std::span<uint32_t>(region.points));
      found.replace.downloadSpan(std::span<uint32_t>(replace));
    }
    for (uint32_t r : replace) region.replace.push_back(r != 0);
    return region;
  }
};

std::vector<Eigen::Vector4f> randomWorld(size_t n, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(-5.f, 5.f);
  std::vector<Eigen::Vector4f> world;
  for (size_t i = 0; i < n; ++i)
    world.emplace_back(u(rng), u(rng), 0.2f * u(rng), i % 97 == 0 ? 0.f : 1.f);
  return world;
}

TEST_F(CrfRegionDeviceTest, FindsTheHostsRegion) {
  const std::vector<Eigen::Vector4f> world = randomWorld(6000, 3);
  for (const uint64_t first_new : {4500u, 5999u, 0u, 6000u})
    for (const uint32_t block : {1024u, 8192u}) {
      SCOPED_TRACE("first new " + std::to_string(first_new) + ", block " + std::to_string(block));
      const CrfRegion host = changedRegion(world, first_new, 0.7);
      const CrfRegion device = onDevice(world, first_new, 0.7, block);
      EXPECT_EQ(device.points, host.points);
      EXPECT_EQ(device.replace, host.replace);
    }
}

TEST_F(CrfRegionDeviceTest, RefusesWhatTheHostRefuses) {
  std::vector<Eigen::Vector4f> world = randomWorld(100, 4);
  world[50] << 1e7f, 0.f, 0.f, 1.f;  // 10^7 cells of 1 from the origin
  EXPECT_THROW(onDevice(world, 40, 1.0, 1024), std::invalid_argument);
  EXPECT_THROW(changedRegion(world, 40, 1.0), std::invalid_argument);
  EXPECT_THROW(onDevice(randomWorld(10, 5), 5, 0.0, 1024), std::invalid_argument);
}

}  // namespace
}  // namespace semap::map
