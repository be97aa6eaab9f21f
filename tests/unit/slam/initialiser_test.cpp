// The two-view initialiser on rendered views: waits while the camera only rotates, then
// recovers the relative pose (direction of travel) and consistent depths; waits for a wide
// baseline while the view lasts, settles for a narrow one when it pans away.
#include <gtest/gtest.h>

#include <algorithm>
#include <random>

#include "slam/two_view_initialiser.h"
#include "slam_fixture.h"

namespace semap::slam {
namespace {

TEST(TwoViewInitialiser, RecoversPoseAndDepthFromTracks) {
  const synthetic::SyntheticViews views(60);
  TwoViewInitialiser initialiser(InitialiserOptions{});
  TwoViewResult result;
  int succeeded_at = -1;
  for (int i = 0; i < 60 && succeeded_at < 0; ++i)
    if (initialiser.addFrame(views.view(i).frame, &result) == InitialiserStatus::kSucceeded)
      succeeded_at = i;
  ASSERT_GT(succeeded_at, 0);
  const SE3 truth = views.poses()[static_cast<size_t>(succeeded_at)].inverse() *
                    views.poses()[static_cast<size_t>(result.reference->index)];
  const double direction_error =
      std::acos(std::clamp(result.current_from_reference.translation().normalized().dot(
                               truth.translation().normalized()),
                           -1.0, 1.0));
  EXPECT_LT(rotationAngle(result.current_from_reference.rotation() * truth.rotation().conjugate()),
            0.005);
  EXPECT_LT(direction_error, 0.1);  // radians
  EXPECT_EQ(result.frames_from_reference.size(),
            static_cast<size_t>(succeeded_at - result.reference->index + 1));
  // Depths agree with the truth up to the one free scale.
  const cv::Mat depth = views.view(result.reference->index).depth;
  std::vector<double> ratio;
  for (size_t k = 0; k < result.pixels.size(); ++k)
    ratio.push_back(result.idepths[k] *
                    depth.at<float>(static_cast<int>(std::lround(result.pixels[k].y())),
                                    static_cast<int>(std::lround(result.pixels[k].x()))));
  std::sort(ratio.begin(), ratio.end());
  const double median = ratio[ratio.size() / 2];
  int close = 0;
  for (double r : ratio) close += std::abs(r / median - 1) < 0.1;
  EXPECT_GE(close, 0.9 * static_cast<double>(ratio.size()));
  EXPECT_GE(result.pixels.size(), 100u);
  // The handheld start pans: the initialiser settled for the narrow baseline, and only the
  // frames that reached it are stereo frames.
  const InitialiserOptions options;
  EXPECT_LT(result.parallax_px, options.good_parallax * 640);
  ASSERT_EQ(result.stereo.size(), result.frames_from_reference.size());
  EXPECT_FALSE(result.stereo.front());
  EXPECT_TRUE(result.stereo.back());
}

TEST(TwoViewInitialiser, WaitsForAWideBaselineWhileTheViewLasts) {
  // Round the room looking in: the reference's view stays, so it waits for 2 % parallax.
  const synthetic::SyntheticViews views(300, "loop");
  const InitialiserOptions options;
  TwoViewInitialiser initialiser(options);
  TwoViewResult result;
  int succeeded_at = -1, waiting = 0;
  for (int i = 0; i < 40 && succeeded_at < 0; ++i) {
    const InitialiserStatus status = initialiser.addFrame(views.view(i).frame, &result);
    if (status == InitialiserStatus::kSucceeded) succeeded_at = i;
    if (status == InitialiserStatus::kWaitingForTranslation &&
        initialiser.lastParallaxPx() >= options.min_parallax * 640)
      ++waiting;  // enough for the narrow rule, not for the wide one
  }
  ASSERT_GT(succeeded_at, 0);
  EXPECT_GE(result.parallax_px, options.good_parallax * 640);
  EXPECT_GT(waiting, 0);
  const SE3 truth = views.poses()[static_cast<size_t>(succeeded_at)].inverse() *
                    views.poses()[static_cast<size_t>(result.reference->index)];
  // Measured: 0.01 degrees and 1 degree of direction.
  EXPECT_LT(rotationAngle(result.current_from_reference.rotation() * truth.rotation().conjugate()),
            0.002);
  EXPECT_LT(std::acos(std::clamp(result.current_from_reference.translation().normalized().dot(
                                     truth.translation().normalized()),
                                 -1.0, 1.0)),
            0.05);
  // The in-between frames with enough parallax are stereo frames too.
  EXPECT_GT(std::count(result.stereo.begin(), result.stereo.end(), true), 3);
}

TEST(TwoViewInitialiser, RotationOnlyIsNotTranslation) {
  std::vector<Eigen::Vector3d> points, from, to;
  const Eigen::Quaterniond r(Eigen::AngleAxisd(0.1, Eigen::Vector3d(0.2, 1, 0).normalized()));
  std::mt19937 rng(4);
  std::uniform_real_distribution<double> u(-0.5, 0.5), z(1, 5);
  for (int i = 0; i < 200; ++i) {
    const Eigen::Vector3d p(u(rng) * 2, u(rng) * 2, z(rng));
    points.push_back(p);
    from.push_back(p.normalized());
    to.push_back((r * p).normalized());
  }
  EXPECT_LT(rotationCompensatedParallax(from, to), 1e-9);
  // A sideways step of a tenth of the nearest depth leaves parallax the rotation cannot explain.
  std::vector<Eigen::Vector3d> moved;
  for (const Eigen::Vector3d& p : points)
    moved.push_back((r * p + Eigen::Vector3d(0.1, 0, 0)).normalized());
  EXPECT_GT(rotationCompensatedParallax(from, moved), 1e-3);
}

}  // namespace
}  // namespace semap::slam
