// Keyframe depth against the truth: a slanted plane seen by posed keyframes whose points are
// a known factor too near; the scale, the accuracy after it, the drift between keyframes,
// and the points that cannot be compared.
#include "eval/keyframe_depth.h"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

namespace semap::eval {
namespace {

const PinholeCamera kCamera = PinholeCamera::fromFieldOfView(64, 48, 60);

// True depth of a slanted plane in the keyframe's camera frame.
double planeDepth(int u, int v) { return 2.0 + 0.02 * u + 0.01 * v; }

cv::Mat planeImage() {
  cv::Mat depth(kCamera.height, kCamera.width, CV_32F);
  for (int v = 0; v < depth.rows; ++v)
    for (int u = 0; u < depth.cols; ++u)
      depth.at<float>(v, u) = static_cast<float>(planeDepth(u, v));
  return depth;
}

// Every fourth pixel's point at its true depth divided by `scale`, with `wrong` of every
// ten points a further 10 % nearer, in the world frame of `pose`.
KeyframeDepthInput keyframe(int id, const SE3& pose, double scale, int wrong) {
  KeyframeDepthInput k{id, id * 0.5, pose, {}, planeImage()};
  int n = 0;
  for (int v = 0; v < kCamera.height; v += 2)
    for (int u = 0; u < kCamera.width; u += 2, ++n) {
      const double z = planeDepth(u, v) / scale * (n % 10 < wrong ? 0.9 : 1.0);
      k.points.push_back(pose * kCamera.unproject(u, v, z));
    }
  return k;
}

const SE3 kPose(Eigen::Quaterniond(Eigen::AngleAxisd(0.4,
                                                     Eigen::Vector3d(1, -2, 0.5).normalized())),
                Eigen::Vector3d(0.3, -1.0, 2.0));

TEST(KeyframeDepth, RecoversEachKeyframesScaleAndAccuracy) {
  const DepthEvaluation e =
      evaluateKeyframeDepth({keyframe(0, kPose, 2.0, 0), keyframe(3, SE3(), 2.2, 3)}, kCamera);
  ASSERT_EQ(e.keyframes.size(), 2u);
  // The true depths are floats: ratios agree to their precision.
  constexpr double kTolerance = 1e-6;
  EXPECT_EQ(e.keyframes[0].id, 0);
  EXPECT_EQ(e.keyframes[0].compared, e.keyframes[0].points);
  EXPECT_NEAR(e.keyframes[0].scale, 2.0, kTolerance);
  EXPECT_DOUBLE_EQ(e.keyframes[0].within_5_percent, 1.0);
  // Three in ten points 10 % too near: the median keeps the scale, they fall outside 5 %.
  const int points = e.keyframes[1].points;
  int wrong = 0;
  for (int n = 0; n < points; ++n) wrong += n % 10 < 3 ? 1 : 0;
  const double right = 1.0 - static_cast<double>(wrong) / points;
  EXPECT_NEAR(e.keyframes[1].scale, 2.2, kTolerance);
  EXPECT_DOUBLE_EQ(e.keyframes[1].within_5_percent, right);
  EXPECT_DOUBLE_EQ(e.keyframes[1].within_2_percent, right);
  EXPECT_NEAR(e.scale_drift, 1.1, kTolerance);
  EXPECT_NEAR(e.scale_spread, 1.1, kTolerance);
  EXPECT_DOUBLE_EQ(e.within_5_percent, (points + points - wrong) / (2.0 * points));
  EXPECT_EQ(e.toJson()["keyframes"].size(), 2u);
}

TEST(KeyframeDepth, SkipsPointsThatCannotBeCompared) {
  KeyframeDepthInput k = keyframe(1, kPose, 1.0, 0);
  const size_t comparable = k.points.size();
  k.points.push_back(kPose * Eigen::Vector3d(0, 0, -1));        // behind
  k.points.push_back(kPose * kCamera.unproject(-20, 10, 2.0));  // outside
  k.true_depth.at<float>(0, 0) = 0;                             // no truth
  const DepthEvaluation e = evaluateKeyframeDepth({k}, kCamera);
  EXPECT_EQ(e.keyframes[0].points, static_cast<int>(comparable) + 2);
  EXPECT_EQ(e.keyframes[0].compared, static_cast<int>(comparable) - 1);
  EXPECT_NEAR(e.keyframes[0].scale, 1.0, 1e-6);

  // A keyframe with nothing to compare has no scale and leaves the drift alone.
  KeyframeDepthInput empty{7, 3.0, SE3(), {}, planeImage()};
  const DepthEvaluation f = evaluateKeyframeDepth({keyframe(0, kPose, 2.0, 0), empty}, kCamera);
  EXPECT_EQ(f.keyframes[1].compared, 0);
  EXPECT_EQ(f.keyframes[1].scale, 0);
  EXPECT_DOUBLE_EQ(f.scale_drift, 1.0);
}

TEST(KeyframeDepth, RejectsADepthImageOfAnotherSize) {
  KeyframeDepthInput k = keyframe(0, kPose, 1.0, 0);
  k.true_depth = cv::Mat(10, 10, CV_32F, cv::Scalar(1));
  EXPECT_THROW(evaluateKeyframeDepth({k}, kCamera), std::invalid_argument);
  k.true_depth = cv::Mat(kCamera.height, kCamera.width, CV_16U, cv::Scalar(1));
  EXPECT_THROW(evaluateKeyframeDepth({k}, kCamera), std::invalid_argument);
}

}  // namespace
}  // namespace semap::eval
