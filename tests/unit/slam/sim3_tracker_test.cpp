// Sim3 alignment between two keyframes with true depth, one of them rescaled: the relative
// rotation, translation and the scale change are recovered.
#include "slam/sim3_tracker.h"

#include <gtest/gtest.h>

#include "slam_fixture.h"

namespace semap::slam {
namespace {

ReferencePtr keyframeFromTruth(const synthetic::RenderedView& view, float scale) {
  DepthMap depth(view.frame, DepthFilterOptions{});
  depth.initialiseFromIdepth(synthetic::SyntheticViews::inverseDepth(view.depth), 1e-4f);
  depth.regularise();
  depth.scale(scale);
  return TrackingReference::fromDepthMap(depth, view.frame->index, SE3());
}

TEST(Sim3Tracker, RecoversRelativePoseAndScale) {
  const synthetic::SyntheticViews views(60);
  const synthetic::RenderedView a = views.view(0), b = views.view(6);
  const float scale_a = 1.0f, scale_b = 1.5f;  // b's map has 1.5x the inverse depth
  const ReferencePtr ra = keyframeFromTruth(a, scale_a), rb = keyframeFromTruth(b, scale_b);
  // b_from_a in b's units: metric b_from_a, then metric -> b units (divide lengths by 1.5).
  const SE3 metric = b.world_from_camera.inverse() * a.world_from_camera;
  const Sim3 truth = Sim3(Eigen::Quaterniond::Identity(), Eigen::Vector3d::Zero(), 1.0 / scale_b) *
                     Sim3(metric) *
                     Sim3(Eigen::Quaterniond::Identity(), Eigen::Vector3d::Zero(), scale_a);
  const Sim3Result r = trackSim3(*ra, *rb, Sim3(), Sim3TrackerOptions{});
  ASSERT_TRUE(r.valid);
  const Sim3 error = r.b_from_a * truth.inverse();
  EXPECT_LT(rotationAngle(error.rotation()), 2e-3);
  EXPECT_LT(error.translation().norm(), 0.01);
  EXPECT_NEAR(r.b_from_a.scale(), truth.scale(), 0.01 * truth.scale());
  EXPECT_GT(r.photometric_quality, 0.8);
  EXPECT_GT(r.depth_quality, 0.8);
}

}  // namespace
}  // namespace semap::slam
