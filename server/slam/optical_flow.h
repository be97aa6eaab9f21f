// Pyramidal Lucas-Kanade that keeps only the tracks it can follow back: shared by the two-view
// initialiser and the self-calibration's feature tracks.
#pragma once

#include <opencv2/core.hpp>
#include <vector>

namespace semap::slam {

// The points of `previous` that pyramidal Lucas-Kanade follows into `grey` and back to within
// `max_forward_backward_px`, landing inside the image (their indices); `next` receives every
// point's position, followed or not.
std::vector<size_t> followedBothWays(const cv::Mat& previous_grey, const cv::Mat& grey,
                                     const std::vector<cv::Point2f>& previous,
                                     std::vector<cv::Point2f>* next, float max_forward_backward_px);

}  // namespace semap::slam
