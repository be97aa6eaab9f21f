// The lens model against OpenCV's own (cv::projectPoints, cv::undistortPoints), and its
// inverse against brute force where OpenCV's iteration is not exact.
#include "core/camera.h"

#include <gtest/gtest.h>

#include <opencv2/calib3d.hpp>
#include <random>
#include <vector>

namespace semap {
namespace {

PinholeCamera distortedCamera() {
  PinholeCamera c = PinholeCamera::fromFieldOfView(640, 480, 75);
  c.distortion = {-0.3, 0.08, 0.001, -0.0015, 0.0};
  return c;
}

TEST(Camera, DistortionIsOpenCvs) {
  const PinholeCamera c = distortedCamera();
  std::mt19937 random(3);
  std::uniform_real_distribution<double> coordinate(-0.7, 0.7);
  std::vector<cv::Point3d> points;
  for (int i = 0; i < 200; ++i) points.emplace_back(coordinate(random), coordinate(random), 1.0);
  const cv::Matx33d k(c.fx, 0, c.cx, 0, c.fy, c.cy, 0, 0, 1);
  std::vector<cv::Point2d> pixels;
  cv::projectPoints(points, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), k,
                    std::vector<double>(c.distortion.begin(), c.distortion.end()), pixels);
  for (size_t i = 0; i < points.size(); ++i) {
    const Eigen::Vector2d p = c.distortedPixel({points[i].x, points[i].y});
    EXPECT_NEAR(p.x(), pixels[i].x, 1e-9);
    EXPECT_NEAR(p.y(), pixels[i].y, 1e-9);
  }
}

TEST(Camera, TheRayOfADistortedPixelLandsOnIt) {
  const PinholeCamera c = distortedCamera();
  int solved = 0;
  for (int v = 0; v < c.height; v += 7)
    for (int u = 0; u < c.width; u += 7) {
      const std::optional<Eigen::Vector2d> ray = c.undistortedRay(u, v);
      ASSERT_TRUE(ray.has_value()) << u << ", " << v;  // this lens does not fold in the image
      const Eigen::Vector2d back = c.distortedPixel(*ray);
      ASSERT_NEAR(back.x(), u, 1e-6);
      ASSERT_NEAR(back.y(), v, 1e-6);
      ++solved;
    }
  EXPECT_GT(solved, 6000);
  // OpenCV's undistortion agrees to well under a pixel of the undistorted image.
  std::vector<cv::Point2d> corner{{0, 0}}, undistorted;
  const cv::Matx33d k(c.fx, 0, c.cx, 0, c.fy, c.cy, 0, 0, 1);
  cv::undistortPoints(corner, undistorted, k,
                      std::vector<double>(c.distortion.begin(), c.distortion.end()), cv::noArray(),
                      cv::noArray(), cv::TermCriteria(cv::TermCriteria::COUNT, 200, 0));
  EXPECT_NEAR(c.undistortedRay(0, 0)->x(), undistorted[0].x, 1e-3);
  EXPECT_NEAR(c.undistortedRay(0, 0)->y(), undistorted[0].y, 1e-3);
}

TEST(Camera, TheFieldOfViewComesBack) {
  for (const double fov : {45.0, 62.7, 90.0})
    EXPECT_NEAR(PinholeCamera::fromFieldOfView(640, 480, fov).horizontalFieldOfView(), fov, 1e-9);
  EXPECT_NEAR(PinholeCamera{}.horizontalFieldOfView(), 62.72, 0.01);  // 640 px, fx = 525
}

TEST(Camera, WithoutDistortionTheRayIsThePinholes) {
  const PinholeCamera c = PinholeCamera::fromFieldOfView(320, 240, 60);
  const Eigen::Vector2d ray = *c.undistortedRay(10, 200);
  EXPECT_DOUBLE_EQ(ray.x(), (10 - c.cx) / c.fx);
  EXPECT_DOUBLE_EQ(ray.y(), (200 - c.cy) / c.fy);
}

TEST(Camera, ALensThatFoldsBackHasNoRayThere) {
  PinholeCamera c = PinholeCamera::fromFieldOfView(640, 480, 120);
  c.distortion = {-0.4, 0, 0, 0, 0};  // r (1 - 0.4 r^2) turns back at r = 0.91
  EXPECT_TRUE(c.undistortedRay(c.cx, c.cy).has_value());
  // The corner's distorted radius (about 2.2 in normalised units) is beyond the model's
  // largest, 0.61: no ray lands there.
  EXPECT_FALSE(c.undistortedRay(0, 0).has_value());
}

}  // namespace
}  // namespace semap
