// The ORB + PnP keyframe alignment that starts loop closure: on rendered keyframes with true
// depth in different units (as after scale drift) it recovers the relative Sim3, and it
// declines views that share nothing.
#include "slam/feature_alignment.h"

#include <gtest/gtest.h>

#include <numbers>

#include "slam_fixture.h"

namespace semap::slam {
namespace {

// A keyframe of rendered view `i` whose map lengths are `units_per_metre` times metres.
KeyframePtr keyframeOf(const synthetic::SyntheticViews& views, int i, float units_per_metre) {
  const synthetic::RenderedView view = views.view(i);
  auto k = std::make_shared<Keyframe>();
  k->id = i;
  k->frame = view.frame;
  auto depth = std::make_shared<DepthMap>(view.frame, DepthFilterOptions{});
  cv::Mat idepth = synthetic::SyntheticViews::inverseDepth(view.depth) / units_per_metre;
  depth->initialiseFromIdepth(idepth, 1e-4f);
  depth->regularise();
  k->depth = depth;
  k->reference = TrackingReference::fromDepthMap(*depth, i, SE3(), /*dense=*/true);
  return k;
}

double degrees(double radians) { return radians * 180.0 / std::numbers::pi; }

TEST(FeatureAlignment, RecoversTheRelativeSimilarityOfTwoKeyframes) {
  // 12 frames of the 300-frame loop: 14 degrees round, 0.4 m apart, as loop keyframes are.
  const synthetic::SyntheticViews views(300, "loop");
  constexpr float kUnitsB = 1.25f;  // B's map 25 % larger than A's (metres)
  const KeyframePtr a = keyframeOf(views, 0, 1.0f);
  const KeyframePtr b = keyframeOf(views, 12, kUnitsB);
  const SE3 truth = views.poses()[12].inverse() * views.poses()[0];  // b_from_a in metres

  const FeatureAlignment f = alignByFeatures(*a, *b);
  ASSERT_TRUE(f.valid) << f.inliers << " inliers of " << f.matches;
  std::cout << "features: " << f.inliers << " inliers of " << f.matches << " matches\n";
  const double rotation_error =
      degrees(rotationAngle(truth.rotation().conjugate() * f.b_from_a.rotation()));
  const Eigen::Vector3d t_true = kUnitsB * truth.translation();
  const double direction_error = degrees(std::acos(
      std::clamp(t_true.normalized().dot(f.b_from_a.translation().normalized()), -1.0, 1.0)));
  EXPECT_LT(rotation_error, 0.3);
  EXPECT_LT(direction_error, 3.0);
  EXPECT_NEAR(f.b_from_a.scale(), kUnitsB, 0.03 * kUnitsB);
  EXPECT_NEAR(f.b_from_a.translation().norm(), t_true.norm(), 0.05 * t_true.norm());
}

TEST(FeatureAlignment, DeclinesViewsThatShareNothing) {
  // Half way round the loop the camera looks at the room from the other side.
  const synthetic::SyntheticViews views(300, "loop");
  const FeatureAlignment f =
      alignByFeatures(*keyframeOf(views, 0, 1.0f), *keyframeOf(views, 150, 1.0f));
  EXPECT_FALSE(f.valid) << f.inliers << " inliers of " << f.matches;
}

}  // namespace
}  // namespace semap::slam
