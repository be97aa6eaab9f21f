#include "core/image_pyramid.h"

#include <stdexcept>

namespace semap {
namespace {

cv::Mat halve(const cv::Mat& image) {
  cv::Mat half(image.rows / 2, image.cols / 2, CV_32F);
  for (int y = 0; y < half.rows; ++y) {
    const float* a = image.ptr<float>(2 * y);
    const float* b = image.ptr<float>(2 * y + 1);
    float* out = half.ptr<float>(y);
    for (int x = 0; x < half.cols; ++x)
      out[x] = 0.25f * (a[2 * x] + a[2 * x + 1] + b[2 * x] + b[2 * x + 1]);
  }
  return half;
}

cv::Mat withGradient(const cv::Mat& image) {
  cv::Mat out(image.size(), CV_32FC3);  // every value written below: no zero fill first
  for (int y = 0; y < image.rows; ++y) {
    const float* row = image.ptr<float>(y);
    cv::Vec3f* o = out.ptr<cv::Vec3f>(y);
    if (y == 0 || y == image.rows - 1) {  // no gradient on the border
      for (int x = 0; x < image.cols; ++x) o[x] = {row[x], 0, 0};
      continue;
    }
    const float* up = image.ptr<float>(y - 1);
    const float* down = image.ptr<float>(y + 1);
    o[0] = {row[0], 0, 0};
    for (int x = 1; x < image.cols - 1; ++x)
      o[x] = {row[x], 0.5f * (row[x + 1] - row[x - 1]), 0.5f * (down[x] - up[x])};
    o[image.cols - 1] = {row[image.cols - 1], 0, 0};
  }
  return out;
}

}  // namespace

ImagePyramid::ImagePyramid(const cv::Mat& grey, const PinholeCamera& camera, int levels,
                           bool finest_gradient) {
  if (grey.type() != CV_32F) throw std::invalid_argument("pyramid: expected a CV_32F image");
  camera.checkImageSize(grey.cols, grey.rows);
  const int divisor = 1 << (levels - 1);
  if (levels < 1 || grey.cols % divisor != 0 || grey.rows % divisor != 0)
    throw std::invalid_argument("pyramid: image size must divide by 2^(levels - 1)");
  levels_.reserve(static_cast<size_t>(levels));
  cv::Mat image = grey;
  PinholeCamera level_camera = camera;
  for (int i = 0; i < levels; ++i) {
    if (i > 0) {
      image = halve(image);
      level_camera = level_camera.scaled(0.5);
    }
    levels_.push_back(
        {image, i > 0 || finest_gradient ? withGradient(image) : cv::Mat(), level_camera});
  }
}

ImagePyramid ImagePyramid::withoutFinestGradient() const {
  ImagePyramid out = *this;
  out.levels_.front().intensity_gradient = cv::Mat();
  return out;
}

ImagePyramid ImagePyramid::withFinestGradient() const {
  ImagePyramid out = *this;
  if (!hasFinestGradient()) out.levels_.front().intensity_gradient = withGradient(levels_[0].image);
  return out;
}

}  // namespace semap
