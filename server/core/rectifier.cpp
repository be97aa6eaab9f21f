#include "core/rectifier.h"

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>
#include <stdexcept>
#include <string>

namespace semap {

Rectifier::Rectifier(const PinholeCamera& input) : input_(input) {
  input_.validate();
  const int width = input.width / kSizeMultiple * kSizeMultiple;
  const int height = input.height / kSizeMultiple * kSizeMultiple;
  if (width == 0 || height == 0)
    throw std::invalid_argument("rectifier: images must be at least " +
                                std::to_string(kSizeMultiple) + " pixels in each direction");
  crop_ = cv::Rect((input.width - width) / 2, (input.height - height) / 2, width, height);
  output_ = input;
  output_.width = width;
  output_.height = height;
  output_.cx -= crop_.x;
  output_.cy -= crop_.y;
  output_.distortion = {};
  if (input.hasDistortion()) {
    const cv::Matx33d k(input.fx, 0, input.cx, 0, input.fy, input.cy, 0, 0, 1);
    const cv::Matx33d k_out(output_.fx, 0, output_.cx, 0, output_.fy, output_.cy, 0, 0, 1);
    const cv::Mat d(input.distortion.size(), 1, CV_64F,
                    const_cast<double*>(input.distortion.data()));
    cv::initUndistortRectifyMap(k, d, cv::noArray(), k_out, cv::Size(width, height), CV_32FC1,
                                map_x_, map_y_);
  }
}

void Rectifier::rectify(const cv::Mat& image, cv::Mat& colour, cv::Mat& grey) const {
  if (image.depth() != CV_8U || (image.channels() != 3 && image.channels() != 1))
    throw std::invalid_argument("rectifier: expected an 8-bit colour or grey image");
  input_.checkImageSize(image.cols, image.rows);
  cv::Mat bgr;
  if (image.channels() == 1)
    cv::cvtColor(image, bgr, cv::COLOR_GRAY2BGR);
  else
    bgr = image;
  if (map_x_.empty())
    colour = bgr(crop_).clone();
  else
    cv::remap(bgr, colour, map_x_, map_y_, cv::INTER_LINEAR, cv::BORDER_REPLICATE);
  cv::Mat grey8;
  cv::cvtColor(colour, grey8, cv::COLOR_BGR2GRAY);
  grey8.convertTo(grey, CV_32F);
}

cv::Mat Rectifier::rectifyLabels(const cv::Mat& labels, uint8_t fill) const {
  if (labels.type() != CV_8U)
    throw std::invalid_argument("rectifier: expected an 8-bit label image");
  input_.checkImageSize(labels.cols, labels.rows);
  if (map_x_.empty()) return labels(crop_).clone();
  cv::Mat out;
  cv::remap(labels, out, map_x_, map_y_, cv::INTER_NEAREST, cv::BORDER_CONSTANT, cv::Scalar(fill));
  return out;
}

}  // namespace semap
