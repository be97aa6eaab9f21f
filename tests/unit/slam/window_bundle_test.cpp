// The window bundle adjustment that places each new keyframe: rendered keyframes with true
// depth, each in its own map units as after scale drift. The newest starts from a wrong pose
// and scale and is put back; with one held keyframe it claims nothing.
#include <gtest/gtest.h>

#include <numbers>

#include "slam/slam_options.h"
#include "slam/window_bundle_adjustment.h"
#include "slam_fixture.h"

namespace semap::slam {
namespace {

using synthetic::keyframeOf;

using synthetic::degrees;

// Keyframes of the handheld sequence 25 frames apart (as its SLAM run makes them), with map
// units of 1, 0.9 and 1.1 x metres, held at their true poses.
struct HeldWindow {
  explicit HeldWindow(const synthetic::SyntheticViews& views) {
    for (const auto& [index, units] : {std::pair{0, 1.0f}, {25, 0.9f}, {50, 1.1f}}) {
      keyframes.push_back(keyframeOf(views, index, units));
      const SE3& pose = views.poses()[static_cast<size_t>(index)];
      held.push_back(
          {keyframes.back().get(), Sim3(pose.rotation(), pose.translation(), 1 / units)});
    }
  }
  std::vector<KeyframePtr> keyframes;
  std::vector<BundleKeyframe> held;
};

constexpr int kNewest = 75;
constexpr float kNewestUnits = 1.25f;

// The newest keyframe's true pose turned by half a degree, 1.5 cm off and 5 % off in scale
// (the corrections the adjustment makes on the handheld run are up to 0.6 degrees, about a
// centimetre and 6 %).
Sim3 wrongStart(const SE3& truth) {
  const Eigen::Quaterniond turn(
      Eigen::AngleAxisd(0.5 * std::numbers::pi / 180, Eigen::Vector3d(1, 1, 0).normalized()));
  return Sim3(truth.rotation() * turn, truth.translation() + Eigen::Vector3d(0.012, -0.006, 0.006),
              1.05 / kNewestUnits);
}

TEST(WindowBundle, PutsTheNewestKeyframeBackFromAWrongPoseAndScale) {
  const synthetic::SyntheticViews views(300);
  const HeldWindow window(views);
  const KeyframePtr newest = keyframeOf(views, kNewest, kNewestUnits);
  const SE3& truth = views.poses()[kNewest];
  const WindowBundleResult r =
      adjustNewestKeyframe({newest.get(), wrongStart(truth)}, window.held, WindowBundleOptions{});
  ASSERT_TRUE(r.valid);
  const double rotation_error =
      degrees(rotationAngle(truth.rotation().conjugate() * r.world_from_keyframe.rotation()));
  const double translation_error =
      (r.world_from_keyframe.translation() - truth.translation()).norm();
  const double scale_error = r.world_from_keyframe.scale() * kNewestUnits - 1;
  std::cout << "window bundle: " << r.residual_blocks << " residual blocks, cost " << r.initial_cost
            << " -> " << r.final_cost << "; error " << rotation_error << " deg, "
            << translation_error * 100 << " cm, scale " << scale_error * 100 << " %\n";
  EXPECT_LT(rotation_error, 0.05);
  EXPECT_LT(translation_error, 0.002);
  EXPECT_LT(std::abs(scale_error), 0.005);
  EXPECT_LT(r.final_cost, 0.5 * r.initial_cost);
}

// A held keyframe that shares its view with an older one but not with the newest (frame 5,
// where the camera looks at what keyframe 0 saw) only constrains points the newest does not
// see. They are decoupled from the newest's pose, so the adjustment leaves them out and
// gives the same result to the bit; solving them too cost 3.7 k more residual blocks.
TEST(WindowBundle, PointsTheNewestDoesNotSeeAreLeftOut) {
  const synthetic::SyntheticViews views(300);
  const HeldWindow window(views);
  const KeyframePtr newest = keyframeOf(views, kNewest, kNewestUnits);
  const Sim3 start = wrongStart(views.poses()[kNewest]);
  const WindowBundleResult without = adjustNewestKeyframe({newest.get(), start}, window.held, {});
  const KeyframePtr other = keyframeOf(views, 5, 1.0f);
  const SE3& pose = views.poses()[5];
  std::vector<BundleKeyframe> held = window.held;
  held.push_back({other.get(), Sim3(pose.rotation(), pose.translation(), 1.0)});
  const WindowBundleResult with = adjustNewestKeyframe({newest.get(), start}, held, {});
  ASSERT_TRUE(without.valid);
  ASSERT_TRUE(with.valid);
  EXPECT_EQ(with.residual_blocks, without.residual_blocks);
  EXPECT_EQ(with.world_from_keyframe.rotation().coeffs(),
            without.world_from_keyframe.rotation().coeffs());
  EXPECT_EQ(with.world_from_keyframe.translation(), without.world_from_keyframe.translation());
  EXPECT_EQ(with.world_from_keyframe.scale(), without.world_from_keyframe.scale());
}

TEST(WindowBundle, OneHeldKeyframeCannotPlaceTheNewest) {
  const synthetic::SyntheticViews views(300);
  const HeldWindow window(views);
  const KeyframePtr newest = keyframeOf(views, kNewest, kNewestUnits);
  const std::vector<BundleKeyframe> one = {window.held.back()};
  EXPECT_FALSE(adjustNewestKeyframe({newest.get(), wrongStart(views.poses()[kNewest])}, one,
                                    WindowBundleOptions{})
                   .valid);
}

TEST(WindowBundle, SlamOptionsRefuseAWindowThatCannotBeSolved) {
  SlamOptions options;
  EXPECT_NO_THROW(options.validate());
  options.optimiser.bundle.coarsest_level = 0;  // below the finest level (1)
  EXPECT_THROW(options.validate(), std::invalid_argument);
  options = {};
  options.optimiser.bundle_window = -1;
  EXPECT_THROW(options.validate(), std::invalid_argument);
  options = {};
  options.optimiser.bundle.points_per_keyframe = 0;
  EXPECT_THROW(options.validate(), std::invalid_argument);
}

}  // namespace
}  // namespace semap::slam
