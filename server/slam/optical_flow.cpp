#include "slam/optical_flow.h"

#include <opencv2/video/tracking.hpp>

namespace semap::slam {

std::vector<size_t> followedBothWays(const cv::Mat& previous_grey, const cv::Mat& grey,
                                     const std::vector<cv::Point2f>& previous,
                                     std::vector<cv::Point2f>* next,
                                     float max_forward_backward_px) {
  next->clear();
  if (previous.empty()) return {};
  std::vector<cv::Point2f> back;
  std::vector<uchar> status, back_status;
  std::vector<float> error;
  const cv::Size window(21, 21);  // 21 px: OpenCV's default, robust at 640x480
  constexpr int kLevels = 3;
  cv::calcOpticalFlowPyrLK(previous_grey, grey, previous, *next, status, error, window, kLevels);
  cv::calcOpticalFlowPyrLK(grey, previous_grey, *next, back, back_status, error, window, kLevels);
  std::vector<size_t> alive;
  const float max_fb2 = max_forward_backward_px * max_forward_backward_px;
  for (size_t i = 0; i < next->size(); ++i) {
    const cv::Point2f d = back[i] - previous[i];
    const cv::Point2f& n = (*next)[i];
    if (!status[i] || !back_status[i] || d.dot(d) > max_fb2) continue;
    if (n.x < 0 || n.y < 0 || n.x > grey.cols - 1 || n.y > grey.rows - 1) continue;
    alive.push_back(i);
  }
  return alive;
}

}  // namespace semap::slam
