// The image pyramid's levels against brute force: each level the 2x2 mean of the one before,
// and per level the intensity with its central differences, zero on the border.
#include "core/image_pyramid.h"

#include <gtest/gtest.h>

#include <random>

namespace semap {
namespace {

cv::Mat randomImage(int width, int height) {
  cv::Mat image(height, width, CV_32F);
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> grey(0, 255);
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x) image.at<float>(y, x) = grey(rng);
  return image;
}

TEST(ImagePyramid, LevelsAreMeansAndGradientsAreCentralDifferences) {
  PinholeCamera camera;
  camera.width = 32;
  camera.height = 24;
  const cv::Mat grey = randomImage(camera.width, camera.height);
  const ImagePyramid pyramid(grey, camera, 3);
  cv::Mat expected = grey;
  for (int level = 0; level < pyramid.levels(); ++level) {
    const PyramidLevel& l = pyramid.level(level);
    if (level > 0) {
      const cv::Mat finer = expected;
      expected = cv::Mat(finer.rows / 2, finer.cols / 2, CV_32F);
      for (int y = 0; y < expected.rows; ++y)
        for (int x = 0; x < expected.cols; ++x)
          expected.at<float>(y, x) =
              0.25f * (finer.at<float>(2 * y, 2 * x) + finer.at<float>(2 * y, 2 * x + 1) +
                       finer.at<float>(2 * y + 1, 2 * x) + finer.at<float>(2 * y + 1, 2 * x + 1));
    }
    ASSERT_EQ(l.image.size(), expected.size());
    ASSERT_EQ(l.camera.width, expected.cols);
    for (int y = 0; y < expected.rows; ++y)
      for (int x = 0; x < expected.cols; ++x) {
        ASSERT_NEAR(l.image.at<float>(y, x), expected.at<float>(y, x), 1e-3f);
        const cv::Vec3f g = l.intensity_gradient.at<cv::Vec3f>(y, x);
        EXPECT_EQ(g[0], l.image.at<float>(y, x));
        const bool border = x == 0 || y == 0 || x == expected.cols - 1 || y == expected.rows - 1;
        const float gx =
            border ? 0 : 0.5f * (l.image.at<float>(y, x + 1) - l.image.at<float>(y, x - 1));
        const float gy =
            border ? 0 : 0.5f * (l.image.at<float>(y + 1, x) - l.image.at<float>(y - 1, x));
        EXPECT_EQ(g[1], gx) << "level " << level << " at " << x << ", " << y;
        EXPECT_EQ(g[2], gy) << "level " << level << " at " << x << ", " << y;
      }
  }
  EXPECT_FALSE(ImagePyramid(grey, camera, 3, false).hasFinestGradient());
  EXPECT_TRUE(ImagePyramid(grey, camera, 3, false).withFinestGradient().hasFinestGradient());
}

}  // namespace
}  // namespace semap
