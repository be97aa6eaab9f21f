// The ORB + PnP keyframe alignment that starts loop closure: on rendered keyframes with true
// depth in different units (as after scale drift) it recovers the relative Sim3, and it
// declines views that share nothing.
#include "slam/feature_alignment.h"

#include <gtest/gtest.h>

#include <numbers>

#include "slam/se3_tracker.h"
#include "slam_fixture.h"

namespace semap::slam {
namespace {

using synthetic::keyframeOf;

using synthetic::degrees;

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

TEST(FeatureAlignment, PlacesAFrameInAKeyframeWithoutAPriorPose) {
  // Relocalisation: a frame 16 frames along the loop (19 degrees, 0.52 m) placed in the
  // keyframe's map (units 0.8 of a metre), and direct tracking from there agrees.
  const synthetic::SyntheticViews views(300, "loop");
  constexpr float kUnits = 0.8f;
  const KeyframePtr keyframe = keyframeOf(views, 0, kUnits);
  const synthetic::RenderedView view = views.view(16);
  const SE3 truth = view.world_from_camera.inverse() * views.poses()[0];  // frame_from_keyframe

  const FeaturePlacement p = placeByFeatures(*keyframe, detectOrb(*keyframe->frame, 1000),
                                             detectOrb(*view.frame, 1000), views.camera());
  ASSERT_TRUE(p.valid) << p.inliers << " inliers of " << p.matches;
  std::cout << "placement: " << p.inliers << " inliers of " << p.matches << " matches\n";
  const Eigen::Vector3d t_true = kUnits * truth.translation();
  EXPECT_LT(degrees(rotationAngle(truth.rotation().conjugate() * p.frame_from_keyframe.rotation())),
            0.5);
  EXPECT_LT((p.frame_from_keyframe.translation() - t_true).norm(), 0.05 * t_true.norm());

  const TrackingResult tracked =
      trackSE3(*keyframe->reference, *view.frame, p.frame_from_keyframe, {}, {});
  EXPECT_TRUE(tracked.valid);
  EXPECT_GT(tracked.quality, 0.8f);
  EXPECT_LT(
      degrees(rotationAngle(truth.rotation().conjugate() * tracked.frame_from_keyframe.rotation())),
      0.1);
  EXPECT_LT((tracked.frame_from_keyframe.translation() - t_true).norm(), 0.01 * t_true.norm());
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
