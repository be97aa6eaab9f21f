// SE3 tracking on rendered frames with true depth: the known motion is recovered, a frame of
// noise is refused; the analytic photometric Jacobian matches finite differences; a frame
// without the gradients a level needs is refused.
#include <gtest/gtest.h>

#include <stdexcept>

#include "slam/se3_tracker.h"
#include "slam_fixture.h"

namespace semap::slam {
namespace {

TEST(Se3Tracker, JacobianMatchesFiniteDifferences) {
  const Eigen::Vector3d p(0.3, -0.2, 2.5);
  const double gx = 7.0, gy = -3.0, fx = 500, fy = 480;
  auto residual = [&](const Vector6d& x) {
    const Eigen::Vector3d q = SE3::exp(x) * p;
    return gx * fx * q.x() / q.z() + gy * fy * q.y() / q.z();
  };
  const Vector6d analytic = photometricJacobian(p, gx, gy, fx, fy);
  for (int k = 0; k < 6; ++k) {
    Vector6d h = Vector6d::Zero();
    h[k] = 1e-6;
    const double numeric = (residual(h) - residual(-h)) / 2e-6;
    EXPECT_NEAR(analytic[k], numeric, 1e-4 * std::max(1.0, std::abs(numeric))) << "component " << k;
  }
}

TEST(Se3Tracker, RecoversKnownMotionWithTrueDepth) {
  const synthetic::SyntheticViews views(60);
  const synthetic::RenderedView key = views.view(0);
  DepthMap depth(key.frame, DepthFilterOptions{});
  depth.initialiseFromIdepth(synthetic::SyntheticViews::inverseDepth(key.depth), 1e-6f);
  depth.regularise();
  const ReferencePtr reference = TrackingReference::fromDepthMap(depth, 0, SE3());
  double mean_depth = 0;
  int n = 0;
  for (int y = 0; y < key.depth.rows; ++y)
    for (int x = 0; x < key.depth.cols; ++x)
      if (key.depth.at<float>(y, x) > 0) {
        mean_depth += key.depth.at<float>(y, x);
        ++n;
      }
  mean_depth /= n;

  for (int target : {2, 5, 8}) {
    const synthetic::RenderedView other = views.view(target);
    const SE3 truth = other.world_from_camera.inverse() * key.world_from_camera;
    const TrackingResult r = trackSE3(*reference, *other.frame, SE3(), {}, TrackerOptions{});
    const SE3 error = r.frame_from_keyframe * truth.inverse();
    EXPECT_TRUE(r.valid);
    EXPECT_LT(rotationAngle(error.rotation()), 1e-3) << "frame " << target;
    EXPECT_LT(error.translation().norm(), 0.01 * mean_depth) << "frame " << target;
    EXPECT_GT(r.quality, 0.8) << "frame " << target;
  }
}

// A frame made without its finest gradients cannot be tracked where the tracker would read
// them (level 0, at 320 x 240); it is refused, not read out of bounds.
TEST(Se3Tracker, RefusesToTrackAtLevelZeroWithoutFinestGradients) {
  const synthetic::SyntheticViews views(10, "handheld", "indoor", /*reduced=*/true);
  const synthetic::RenderedView key = views.view(0);
  DepthMap depth(key.frame, DepthFilterOptions{});
  depth.initialiseFromIdepth(synthetic::SyntheticViews::inverseDepth(key.depth), 1e-6f);
  const ReferencePtr reference = TrackingReference::fromDepthMap(depth, 0, SE3());
  const FramePtr other = views.view(2).frame;
  ASSERT_EQ(finestTrackingLevel(TrackerOptions{}, other->grey().cols), 0);
  EXPECT_TRUE(trackSE3(*reference, *other, SE3(), {}, TrackerOptions{}).valid);
  EXPECT_THROW(trackSE3(*reference, *withoutFinestGradients(*other), SE3(), {}, TrackerOptions{}),
               std::logic_error);
}

// A frame of noise (a covered lens, a cut) is not the keyframe's scene, whatever brightness
// would explain it: its intensities do not correlate with the keyframe's, a real view's do.
TEST(Se3Tracker, AFrameOfNoiseIsNotValidAndARealViewIs) {
  const synthetic::SyntheticViews views(10, "handheld", "indoor", /*reduced=*/true);
  const synthetic::RenderedView key = views.view(0);
  DepthMap depth(key.frame, DepthFilterOptions{});
  depth.initialiseFromIdepth(synthetic::SyntheticViews::inverseDepth(key.depth), 1e-6f);
  depth.regularise();
  const ReferencePtr reference = TrackingReference::fromDepthMap(depth, 0, SE3());
  const synthetic::RenderedView other = views.view(3);
  const TrackingResult real = trackSE3(*reference, *other.frame, SE3(), {}, TrackerOptions{});
  EXPECT_TRUE(real.valid);
  EXPECT_GT(real.correlation, 0.9);
  cv::RNG rng(5);
  TrackerOptions held;  // the brightness held near the keyframe's, so the gain cannot tell
  held.brightness_prior = 1.0f;
  const TrackingResult r = trackSE3(
      *reference, *synthetic::SyntheticViews::noiseFrame(rng, 1, views.camera()), SE3(), {}, held);
  EXPECT_FALSE(r.valid);
  EXPECT_LT(std::abs(r.correlation), 0.2);
}

// A sparse keyframe holds too few points at the coarse levels while the finer ones hold plenty
// (a map thinned by a repeating texture does, and the frames after it were lost): the coarse
// levels are skipped and the finer ones still find the pose. Here the true depth is kept in
// 30 blobs of 14 x 14 pixels, 48 apart: about one point per blob at level 4, fifty at level 0.
TEST(Se3Tracker, SkipsCoarseLevelsWithTooFewPointsAndTracksOnTheFinerOnes) {
  const synthetic::SyntheticViews views(10, "handheld", "indoor", /*reduced=*/true);
  const synthetic::RenderedView key = views.view(0);
  const cv::Mat idepth = synthetic::SyntheticViews::inverseDepth(key.depth);
  cv::Mat blobs = cv::Mat::zeros(idepth.size(), idepth.type());
  for (int y = 16; y + 14 <= idepth.rows - 16; y += 48)
    for (int x = 16; x + 14 <= idepth.cols - 16; x += 48) {
      const cv::Rect blob(x, y, 14, 14);
      idepth(blob).copyTo(blobs(blob));
    }
  DepthMap depth(key.frame, DepthFilterOptions{});
  depth.initialiseFromIdepth(blobs, 1e-6f);
  const ReferencePtr reference = TrackingReference::fromDepthMap(depth, 0, SE3());
  const TrackerOptions options;
  ASSERT_LT(reference->levels[options.coarsest_level].size(), size_t(options.min_points));
  ASSERT_GT(reference->levels[0].size(), size_t(20 * options.min_points));
  const double mean_depth = cv::mean(key.depth, key.depth > 0)[0];

  for (int target : {1, 2}) {
    const synthetic::RenderedView other = views.view(target);
    const SE3 truth = other.world_from_camera.inverse() * key.world_from_camera;
    const TrackingResult r = trackSE3(*reference, *other.frame, SE3(), {}, options);
    const SE3 error = r.frame_from_keyframe * truth.inverse();
    EXPECT_TRUE(r.valid) << "frame " << target;
    EXPECT_GT(r.quality, 0.9) << "frame " << target;
    EXPECT_LT(rotationAngle(error.rotation()), 5e-3) << "frame " << target;
    EXPECT_LT(error.translation().norm(), 0.01 * mean_depth) << "frame " << target;
  }
}

// Tracking stops at the coarsest level still TrackerOptions::finest_width pixels wide.
TEST(Se3Tracker, StopsAtTheCoarsestLevelAtLeastTheFinestWidthWide) {
  const TrackerOptions options;  // 320 pixels, coarsest level 4
  EXPECT_EQ(finestTrackingLevel(options, 640), 1);
  EXPECT_EQ(finestTrackingLevel(options, 639), 0);
  EXPECT_EQ(finestTrackingLevel(options, 480), 0);
  EXPECT_EQ(finestTrackingLevel(options, 320), 0);
  EXPECT_EQ(finestTrackingLevel(options, 160), 0);
  EXPECT_EQ(finestTrackingLevel(options, 1920), 2);
  TrackerOptions coarse;
  coarse.finest_width = 10;
  EXPECT_EQ(finestTrackingLevel(coarse, 1920), coarse.coarsest_level);
}

}  // namespace
}  // namespace semap::slam
