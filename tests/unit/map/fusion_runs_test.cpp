// Culling runs of map points before fusion: never a run with a point that fusion would
// update (brute force, with the GPU's float projection as the reference writes it), most
// runs that lie wholly outside the view, and runs merged only where a dispatch may cover
// them.
#include "map/fusion_runs.h"

#include <gtest/gtest.h>

#include <random>

#include "map/gpu_semantic_map.h"

namespace semap::map {
namespace {

// What fusion does with a point (before the occlusion test): projected into the image by
// the shader's float arithmetic (shaders/fuse_labels.comp, gpu::reference::fuseLabels).
bool projectsIntoImage(const Eigen::Vector3f& x, const Eigen::Matrix<double, 3, 4>& t,
                       const PinholeCamera& c, float near) {
  const Eigen::Matrix<float, 3, 4> f = t.cast<float>();
  const float cx = f(0, 0) * x.x() + f(0, 1) * x.y() + f(0, 2) * x.z() + f(0, 3);
  const float cy = f(1, 0) * x.x() + f(1, 1) * x.y() + f(1, 2) * x.z() + f(1, 3);
  const float cz = f(2, 0) * x.x() + f(2, 1) * x.y() + f(2, 2) * x.z() + f(2, 3);
  if (!(cz > near)) return false;
  const float u = (float(c.fx) * cx + (float(c.cx) + 0.5f) * cz) / cz;
  const float v = (float(c.fy) * cy + (float(c.cy) + 0.5f) * cz) / cz;
  return u >= 0 && v >= 0 && u < c.width && v < c.height;
}

Eigen::Matrix<double, 3, 4> randomSimilarity(std::mt19937& rng) {
  std::uniform_real_distribution<double> u(-1, 1);
  const Eigen::Matrix3d r =
      Eigen::AngleAxisd(M_PI * u(rng), Eigen::Vector3d(u(rng), u(rng), u(rng)).normalized())
          .toRotationMatrix();
  Eigen::Matrix<double, 3, 4> t;
  t.leftCols<3>() = (1 + 0.5 * u(rng)) * r;
  t.col(3) = Eigen::Vector3d(u(rng), u(rng), 2 * u(rng));
  return t;
}

TEST(FusionRuns, CullingNeverDropsAPointThatProjectsIntoTheImage) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<float> u(-1, 1);
  const PinholeCamera camera = PinholeCamera::fromFieldOfView(64, 48, 70.0);
  int culled = 0, boxes = 0;
  for (int trial = 0; trial < 3000; ++trial) {
    const Eigen::Matrix<double, 3, 4> t = randomSimilarity(rng);
    // A small box somewhere around the camera, and points in it, some on its faces.
    const Eigen::Vector3f centre(3 * u(rng), 3 * u(rng), 3 * u(rng));
    const Eigen::Vector3f half = 0.3f * Eigen::Vector3f(1 + u(rng), 1 + u(rng), 1 + u(rng));
    Eigen::AlignedBox3f box(centre - half, centre + half);
    const bool visible = mayBeSeen(box, t, camera, 1e-3);
    ++boxes;
    culled += !visible;
    if (visible) continue;
    for (int k = 0; k < 200; ++k) {
      Eigen::Vector3f x = centre + half.cwiseProduct(Eigen::Vector3f(u(rng), u(rng), u(rng)));
      if (k % 4 == 0) x[k % 3] = centre[k % 3] + (k % 8 == 0 ? half[k % 3] : -half[k % 3]);
      ASSERT_FALSE(projectsIntoImage(x, t, camera, 1e-3f))
          << "trial " << trial << ": a culled box holds a point that projects into the image";
    }
  }
  // Most random boxes around a camera with a 70-degree view lie outside it.
  EXPECT_GT(culled, boxes / 2);
}

TEST(FusionRuns, ABoxInFrontIsSeenAndOnesBehindOrBesideAreNot) {
  const PinholeCamera camera = PinholeCamera::fromFieldOfView(640, 480, 60.0);
  const Eigen::Matrix<double, 3, 4> identity = Eigen::Matrix<double, 3, 4>::Identity();
  auto box = [](float x, float y, float z) {
    return Eigen::AlignedBox3f(Eigen::Vector3f(x - 0.1f, y - 0.1f, z - 0.1f),
                               Eigen::Vector3f(x + 0.1f, y + 0.1f, z + 0.1f));
  };
  EXPECT_TRUE(mayBeSeen(box(0, 0, 2), identity, camera, 1e-3));
  EXPECT_TRUE(mayBeSeen(box(0, 0, 0), identity, camera, 1e-3));  // around the camera
  EXPECT_FALSE(mayBeSeen(box(0, 0, -2), identity, camera, 1e-3));
  EXPECT_FALSE(mayBeSeen(box(5, 0, 2), identity, camera, 1e-3));
  EXPECT_FALSE(mayBeSeen(box(-5, 0, 2), identity, camera, 1e-3));
  EXPECT_FALSE(mayBeSeen(box(0, 5, 2), identity, camera, 1e-3));
  EXPECT_FALSE(mayBeSeen(box(0, -5, 2), identity, camera, 1e-3));
  EXPECT_FALSE(mayBeSeen(Eigen::AlignedBox3f(), identity, camera, 1e-3));  // empty
}

std::vector<MapPoint> pointsOf(uint32_t keyframe, size_t count, float z) {
  std::vector<MapPoint> points(count);
  for (MapPoint& p : points) p = {keyframe, Eigen::Vector3f(0, 0, z), Eigen::Vector3f::Zero(), {}};
  return points;
}

TEST(FusionRuns, RunsSplitByKeyframeAndLength) {
  std::vector<PointRun> runs;
  appendRuns(runs, 0, 0, pointsOf(1, kRunPoints + 5, 2));
  appendRuns(runs, 0, kRunPoints + 5, pointsOf(2, 3, 2));
  appendRuns(runs, 1, 0, pointsOf(2, 3, 2));  // another block
  ASSERT_EQ(runs.size(), 4u);
  EXPECT_EQ(runs[0].count, kRunPoints);
  EXPECT_EQ(runs[1].first, kRunPoints);
  EXPECT_EQ(runs[1].count, 5u);
  EXPECT_EQ(runs[2].keyframe, 2u);
  EXPECT_EQ(runs[3].block, 1u);
  EXPECT_EQ(runs[3].first, 0u);
}

TEST(FusionRuns, VisibleRunsMergeAcrossShortGapsOfTheirKeyframeOnly) {
  const PinholeCamera camera = PinholeCamera::fromFieldOfView(64, 48, 60.0);
  const Eigen::Matrix<double, 3, 4> identity = Eigen::Matrix<double, 3, 4>::Identity();
  auto transform = [&](uint32_t k) { return k == 9 ? nullptr : &identity; };  // 9: no pose
  std::vector<PointRun> runs;  // made by hand: each with a box of its own
  uint32_t at = 0;
  auto add = [&](uint32_t keyframe, uint32_t count, float z) {
    runs.push_back(
        {0, at, count, keyframe,
         Eigen::AlignedBox3f(Eigen::Vector3f(-0.1f, -0.1f, z), Eigen::Vector3f(0.1f, 0.1f, z))});
    at += count;
  };
  add(1, 100, 2);             // seen
  add(1, 200, -2);            // behind: a short gap of the same keyframe
  add(1, 100, 2);             // merged with the first
  add(1, kMergeGap + 1, -2);  // a long gap
  add(1, 100, 2);             // a dispatch of its own
  add(2, 10, -2);             // another keyframe between
  add(1, 100, 2);             // not merged across it
  add(9, 50, 2);              // no pose: left out
  uint64_t tested = 0;
  const auto lists = visibleRuns(runs, 1, 1 << 20, 0, transform, camera, 1e-3, 0, &tested);
  ASSERT_EQ(lists.size(), 1u);
  const std::vector<gpu::FusionRun>& l = lists[0];
  ASSERT_EQ(l.size(), 3u);
  EXPECT_EQ(l[0].first, 0u);
  EXPECT_EQ(l[0].count, 400u);
  EXPECT_EQ(l[1].first, 400u + kMergeGap + 1);
  EXPECT_EQ(l[1].count, 100u);
  EXPECT_EQ(l[2].first, 400u + kMergeGap + 1 + 110);
  EXPECT_EQ(tested, 600u);
  EXPECT_FLOAT_EQ(l[0].observer_from_keyframe[0], 1.f);

  // From a first point on: runs before it are left out, the one it falls in is cut.
  const auto later = visibleRuns(runs, 1, 1 << 20, 350, transform, camera, 1e-3, 0, &tested);
  ASSERT_EQ(later[0].size(), 3u);
  EXPECT_EQ(later[0][0].first, 350u);
  EXPECT_EQ(later[0][0].count, 50u);
}

}  // namespace
}  // namespace semap::map
