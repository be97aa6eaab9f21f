// The simulated CNN: measured single-frame accuracy within 3 points of the knob on frames it
// was not calibrated on, errors in blobs that change from frame to frame, probabilities that
// sum to one, determinism.
#include "synth/simulated_cnn.h"

#include <gtest/gtest.h>

#include "synth/renderer.h"
#include "synth/trajectory.h"

namespace semap::synth {
namespace {

std::vector<cv::Mat> labelFrames(const Scene& scene, const std::string& trajectory, int count) {
  const PinholeCamera camera = PinholeCamera::fromFieldOfView(320, 240, 62.7);
  const auto poses = makeTrajectory(scene, trajectory, count * 10, 2);
  std::vector<cv::Mat> labels;
  for (int i = 0; i < count; ++i)
    labels.push_back(render(scene, camera, poses[i * 10], {.supersampling = 1}).label);
  return labels;
}

class SimulatedCnnAccuracy : public ::testing::TestWithParam<double> {};

TEST_P(SimulatedCnnAccuracy, MatchesTheKnobWithinThreePoints) {
  const Scene scene = indoorRoom(2);
  const std::vector<cv::Mat> frames = labelFrames(scene, "handheld", 10);
  SimulatedCnnOptions options;
  options.accuracy = GetParam();
  // Calibrated on every other frame, measured on the others: the mean is within 3 points
  // of the knob; single frames vary with their mix of classes (some are confused more).
  const SimulatedCnn cnn(scene.classes, options,
                         {frames[0], frames[2], frames[4], frames[6], frames[8]});
  double sum = 0;
  for (int f = 1; f < 10; f += 2) {
    const double accuracy = pixelAccuracy(cnn.predict(frames[f], f), frames[f], scene.classes);
    EXPECT_NEAR(accuracy, options.accuracy, 0.07) << "frame " << f;
    sum += accuracy;
  }
  EXPECT_NEAR(sum / 5, options.accuracy, 0.03);
}

INSTANTIATE_TEST_SUITE_P(Knobs, SimulatedCnnAccuracy, ::testing::Values(0.5, 0.7, 0.85));

TEST(SimulatedCnn, OutdoorAccuracyToo) {
  const Scene scene = outdoorStreet(2);
  const std::vector<cv::Mat> frames = labelFrames(scene, "driving", 6);
  const SimulatedCnn cnn(scene.classes, {}, {frames[0], frames[2], frames[4]});
  double sum = 0;
  for (int f = 1; f < 6; f += 2)
    sum += pixelAccuracy(cnn.predict(frames[f], f), frames[f], scene.classes);
  EXPECT_NEAR(sum / 3, 0.70, 0.03);
}

TEST(SimulatedCnn, ErrorsDifferBetweenFramesAndComeInBlobs) {
  const Scene scene = indoorRoom(2);
  const cv::Mat labels = labelFrames(scene, "handheld", 1)[0];
  const SimulatedCnn cnn(scene.classes, {}, {labels});
  const ScoreMap a = cnn.predict(labels, 10), b = cnn.predict(labels, 11);
  size_t differ = 0, wrong = 0, wrong_with_wrong_neighbour = 0;
  for (int y = 0; y < labels.rows; ++y)
    for (int x = 0; x + 1 < labels.cols; ++x) {
      differ += a.argmax(x, y) != b.argmax(x, y);
      if (a.argmax(x, y) != labels.at<uint8_t>(y, x)) {
        ++wrong;
        wrong_with_wrong_neighbour += a.argmax(x + 1, y) != labels.at<uint8_t>(y, x + 1);
      }
    }
  const double pixels = labels.rows * (labels.cols - 1.0);
  EXPECT_GT(differ / pixels, 0.15);  // the same labels, other noise: other errors
  // Spatially correlated: a wrong pixel's neighbour is far more often wrong than the 30 %
  // base rate.
  EXPECT_GT(static_cast<double>(wrong_with_wrong_neighbour) / wrong, 0.8);
}

TEST(SimulatedCnn, ProbabilitiesSumToOneAndAreDeterministic) {
  const Scene scene = indoorRoom(2);
  const cv::Mat labels = labelFrames(scene, "handheld", 1)[0];
  const SimulatedCnn cnn(scene.classes, {}, {labels});
  const ScoreMap a = cnn.predict(labels, 3), b = cnn.predict(labels, 3);
  EXPECT_EQ(a.data, b.data);
  for (int y = 0; y < a.height; y += 7)
    for (int x = 0; x < a.width; x += 7) {
      int sum = 0;
      for (int c = 0; c < a.classes; ++c) sum += a.pixel(x, y)[c];
      EXPECT_NEAR(sum, 255, a.classes);  // rounding of each class to 1/255
    }
}

TEST(SimulatedCnn, RefusesBadOptions) {
  const ClassSet nyu = *builtinClassSet("nyu13");
  const cv::Mat labels(10, 10, CV_8U, cv::Scalar(3));
  EXPECT_THROW(SimulatedCnn(nyu, {.accuracy = 1.5}, {labels}), std::invalid_argument);
  EXPECT_THROW(SimulatedCnn(nyu, {}, {}), std::invalid_argument);
  const cv::Mat all_void(10, 10, CV_8U, cv::Scalar(255));
  EXPECT_THROW(SimulatedCnn(nyu, {}, {all_void}), std::invalid_argument);
}

}  // namespace
}  // namespace semap::synth
