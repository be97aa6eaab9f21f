// The map evaluation on a scene small enough to count by hand: two frames, two points, truth
// images written for the test.
#include "pipeline/map_evaluation.h"

#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>

#include "support/temp_dir.h"

namespace semap::pipeline {
namespace {

// 32 x 32 pixels, focal length 32, pixel centres on integer coordinates.
PinholeCamera smallCamera() {
  PinholeCamera c;
  c.width = c.height = 32;
  c.fx = c.fy = 32;
  c.cx = c.cy = 15.5;
  return c;
}

// The point seen at pixel (u, v) at depth z from a camera at the origin.
Eigen::Vector3f at(const PinholeCamera& c, double u, double v, double z) {
  return Eigen::Vector3f(static_cast<float>((u - c.cx) / c.fx * z),
                         static_cast<float>((v - c.cy) / c.fy * z), static_cast<float>(z));
}

MappedPoint point(const Eigen::Vector3f& position, uint8_t label) {
  return {position, {0, 0, 0}, label, label, 1.0f, 1.0f, /*keyframe=*/0, /*dynamic=*/false};
}

class MapEvaluationTest : public ::testing::Test {
 protected:
  // Frame f0 (keyframe 0) at the origin; f1 moved 0.75 to the left, so that a point at depth 2
  // appears 12 pixels further right and one at depth 4, 6 pixels.
  // Truth: columns < 16 class 1, the others class 2; f0's rows < 4 are void.
  void SetUp() override {
    cv::Mat truth(32, 32, CV_8U, cv::Scalar(2));
    truth.colRange(0, 16).setTo(1);
    cv::imwrite((dir_ / "f1.png").string(), truth);
    truth.rowRange(0, 4).setTo(255);
    cv::imwrite((dir_ / "f0.png").string(), truth);
    const Sim3 moved(Eigen::Quaterniond::Identity(), Eigen::Vector3d(-0.75, 0, 0), 1.0);
    frames_ = {{0, "f0", 0, Sim3()}, {1, "f1", -1, moved}};
    single_ = {{"f0", cv::Mat(32, 32, CV_8U, cv::Scalar(2))},
               {"f1", cv::Mat(32, 32, CV_8U, cv::Scalar(2))}};
    // A: class 1 where it was made, on class 2 in f1. B: made at a void pixel of f0.
    points_ = {point(at(camera_, 8, 8, 2), 1), point(at(camera_, 20, 2, 4), 2)};
  }

  PinholeCamera camera_ = smallCamera();
  Rectifier rectifier_{camera_};
  test::TempDir dir_{"map-evaluation"};
  std::vector<EvaluatedFrame> frames_;
  std::map<std::string, cv::Mat> single_;
  std::vector<MappedPoint> points_;
};

TEST_F(MapEvaluationTest, CountsEveryLabelledFrameAndTheCeilingOfTheMapsGeometry) {
  const MapEvaluation e = evaluateMap(points_, frames_, rectifier_, 3, dir_, single_);
  // f0: A (B's truth is void); f1: A and B.
  EXPECT_EQ(e.frames, 2);
  EXPECT_EQ(e.keyframes, 1);
  EXPECT_EQ(e.pixels, 3u);
  EXPECT_DOUBLE_EQ(e.single.pixel_avg, 2.0 / 3);  // class 2 everywhere: right in f1
  EXPECT_DOUBLE_EQ(e.fused.pixel_avg, 2.0 / 3);   // A right in f0 only, B right in f1
  ASSERT_TRUE(e.ceiling.has_value());
  // A carries its own pixel's truth, 1: right in f0, wrong in f1 where class 2 is seen; B's
  // own pixel is void, so no label of it is known to be right.
  EXPECT_DOUBLE_EQ(e.ceiling->pixel_avg, 1.0 / 3);
  EXPECT_DOUBLE_EQ(e.ceiling->per_class[1], 1.0);
  EXPECT_DOUBLE_EQ(e.ceiling->per_class[2], 0.0);
  EXPECT_NE(e.table(loadClassSet("camvid11")).find("ceiling"), std::string::npos);
  EXPECT_TRUE(e.toJson(loadClassSet("camvid11")).contains("ceiling"));
}

TEST_F(MapEvaluationTest, NoCeilingWhenAKeyframeHasNoTruth) {
  std::filesystem::remove(dir_ / "f0.png");
  const MapEvaluation e = evaluateMap(points_, frames_, rectifier_, 3, dir_, single_);
  EXPECT_EQ(e.frames, 1);
  EXPECT_FALSE(e.ceiling.has_value());
  EXPECT_FALSE(e.toJson(loadClassSet("camvid11")).contains("ceiling"));
}

}  // namespace
}  // namespace semap::pipeline
