// The motion check on scenes with known answers: a wall 6 m away seen from two cameras a
// metre apart, with boxes in front of it rendered into each view's inverse depth as they
// stood when that view was taken.
#include "map/motion_check.h"

#include <gtest/gtest.h>

namespace semap::map {
namespace {

const PinholeCamera kCamera = PinholeCamera::fromFieldOfView(160, 120, 60.0);
constexpr float kRelativeSigma = 0.02f;

// A square patch facing the cameras at depth z, centred on (x, y) (world, metres).
struct Patch {
  double x, y, z, half;
};

// The view's inverse depth: the nearest of the wall (z = 6) and the patches at each pixel,
// measured everywhere (a dense view: the worst case for false violations).
DepthView render(const Eigen::Vector3d& camera_position, const std::vector<Patch>& patches) {
  DepthView view;
  view.world_from_camera = Sim3(Eigen::Quaterniond::Identity(), camera_position, 1.0);
  view.camera = kCamera;
  view.inverse_depth = cv::Mat(kCamera.height, kCamera.width, CV_32F);
  view.sigma = cv::Mat(kCamera.height, kCamera.width, CV_32F);
  for (int v = 0; v < kCamera.height; ++v)
    for (int u = 0; u < kCamera.width; ++u) {
      const double rx = (u - kCamera.cx) / kCamera.fx, ry = (v - kCamera.cy) / kCamera.fy;
      double z = 6.0 - camera_position.z();
      for (const Patch& p : patches) {
        const double dz = p.z - camera_position.z();
        const double x = camera_position.x() + rx * dz, y = camera_position.y() + ry * dz;
        if (dz > 0 && dz < z && std::abs(x - p.x) <= p.half && std::abs(y - p.y) <= p.half) z = dz;
      }
      view.inverse_depth.at<float>(v, u) = static_cast<float>(1.0 / z);
      view.sigma.at<float>(v, u) = static_cast<float>(kRelativeSigma / z);
    }
  return view;
}

// A world point as a tested point of a keyframe at `keyframe_position`.
TestedPoint pointAt(const Eigen::Vector3d& world, const Eigen::Vector3d& keyframe_position) {
  return {(world - keyframe_position).cast<float>(), kRelativeSigma};
}

TEST(MotionCheck, ABoxThatLeftIsDynamicWhatStayedAndTheWallAreNot) {
  const Eigen::Vector3d keyframe(0, 0, 0), later(1.0, 0, 0);
  // The keyframe saw two boxes at 3 m, at x = 0 and x = 1.6; by the later view the first has
  // gone, the second is still there.
  const Patch parked{1.6, 0.0, 3.0, 0.2};
  const std::vector<DepthView> views = {render(later, {parked})};
  const std::vector<TestedPoint> points = {
      pointAt({0.0, 0.1, 3.0}, keyframe),   // on the box that left
      pointAt({1.6, 0.1, 3.0}, keyframe),   // on the box that stayed
      pointAt({0.5, -0.5, 6.0}, keyframe),  // on the wall
  };
  const Sim3 world_from_keyframe(Eigen::Quaterniond::Identity(), keyframe, 1.0);
  const std::vector<MotionVerdict> v = checkMotion(points, world_from_keyframe, views);
  ASSERT_EQ(v.size(), 3u);
  // Without the later view nothing contradicts anything.
  for (const MotionVerdict& alone : checkMotion(points, world_from_keyframe, {}))
    EXPECT_FALSE(alone.dynamic);
  EXPECT_TRUE(v[0].dynamic);
  EXPECT_EQ(v[0].violations, 1);
  EXPECT_FALSE(v[1].dynamic);
  EXPECT_EQ(v[1].supports, 1);
  EXPECT_FALSE(v[2].dynamic);
  EXPECT_EQ(v[2].supports, 1);
}

TEST(MotionCheck, AWallPointHiddenBehindANewBoxIsOccludedNotDynamic) {
  const Eigen::Vector3d keyframe(0, 0, 0), later(1.0, 0, 0);
  // A box arrives between the later camera and a wall point the keyframe saw.
  const Eigen::Vector3d wall(1.0, 0.0, 6.0);
  const Patch arrived{1.0, 0.0, 3.0, 0.4};
  const std::vector<DepthView> views = {render(later, {arrived})};
  const std::vector<TestedPoint> points = {pointAt(wall, keyframe)};
  const std::vector<MotionVerdict> v =
      checkMotion(points, Sim3(Eigen::Quaterniond::Identity(), keyframe, 1.0), views);
  EXPECT_FALSE(v[0].dynamic);
  EXPECT_EQ(v[0].violations, 0);
}

TEST(MotionCheck, SupportFromAnyViewOutweighsALookThrough) {
  const Eigen::Vector3d keyframe(0, 0, 0);
  const Patch box{0.0, 0.0, 3.0, 0.3};
  // One view saw the box where the point is, the other did not: not enough to call it moving.
  const std::vector<DepthView> views = {render({0.5, 0, 0}, {box}), render({1.0, 0, 0}, {})};
  const std::vector<TestedPoint> points = {pointAt({0.0, 0.0, 3.0}, keyframe)};
  const std::vector<MotionVerdict> v =
      checkMotion(points, Sim3(Eigen::Quaterniond::Identity(), keyframe, 1.0), views);
  EXPECT_EQ(v[0].supports, 1);
  EXPECT_EQ(v[0].violations, 1);
  EXPECT_FALSE(v[0].dynamic);
}

TEST(MotionCheck, PointsOutsideEveryViewAreStatic) {
  const std::vector<DepthView> views = {render({0, 0, 0}, {})};
  const std::vector<TestedPoint> points = {pointAt({0, 0, -2.0}, {0, 0, 0}),   // behind
                                           pointAt({50, 0, 3.0}, {0, 0, 0})};  // off the side
  for (const MotionVerdict& v :
       checkMotion(points, Sim3(Eigen::Quaterniond::Identity(), {0, 0, 0}, 1.0), views)) {
    EXPECT_FALSE(v.dynamic);
    EXPECT_EQ(v.supports + v.violations, 0);
  }
}

TEST(MotionCheck, BadOptionsAreRefused) {
  MotionCheckOptions o;
  o.radius = -1;
  EXPECT_THROW(o.validate(), std::invalid_argument);
  o = {};
  o.sigmas = 0;
  EXPECT_THROW(o.validate(), std::invalid_argument);
  o = {};
  o.min_violations = 0;
  EXPECT_THROW(o.validate(), std::invalid_argument);
}

}  // namespace
}  // namespace semap::map
