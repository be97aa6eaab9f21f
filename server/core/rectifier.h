// Turns input images into what SLAM works on: undistorted (OpenCV's radial-tangential model),
// grey, and cropped symmetrically to a multiple of 16 pixels in each direction, so that every
// level of a 5-level pyramid has whole pixels. The output camera has no distortion.
#pragma once

#include <opencv2/core.hpp>

#include "core/camera.h"

namespace semap {

class Rectifier {
 public:
  // Pyramid levels need sizes divisible by 2^(levels - 1); 16 gives five levels.
  static constexpr int kSizeMultiple = 16;

  explicit Rectifier(const PinholeCamera& input);

  const PinholeCamera& inputCamera() const { return input_; }
  const PinholeCamera& outputCamera() const { return output_; }

  // `image` is CV_8UC3 (BGR) or CV_8UC1 of the input camera's size (throws otherwise).
  // Returns the rectified colour image (CV_8UC3) and grey image (CV_32F, 0..255).
  void rectify(const cv::Mat& image, cv::Mat& colour, cv::Mat& grey) const;
  // A label image (CV_8U class indices) of the input camera's size, resampled to the nearest
  // pixel; pixels from outside the input are `fill`.
  cv::Mat rectifyLabels(const cv::Mat& labels, uint8_t fill = 255) const;

 private:
  PinholeCamera input_, output_;
  cv::Rect crop_;          // the output's window in the undistorted image
  cv::Mat map_x_, map_y_;  // remap tables; empty when there is no distortion
};

}  // namespace semap
