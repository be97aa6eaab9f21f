#include "slam/final_depth.h"

namespace semap::slam {

FinalDepth::FinalDepth(const DepthMap& depth, FramePtr keyframe)
    : keyframe_(keyframe ? std::move(keyframe) : depth.keyframe()),
      options_(depth.options()),
      width_(depth.width()),
      height_(depth.height()) {
  for (int y = 0; y < height_; ++y)
    for (int x = 0; x < width_; ++x) {
      const DepthHypothesis& h = depth.at(x, y);
      if (!h.valid) continue;
      points_.push_back({static_cast<uint16_t>(x), static_cast<uint16_t>(y), h.validity,
                         h.idepth_smoothed, h.variance, h.variance_smoothed});
    }
}

cv::Mat FinalDepth::denseIdepth() const {
  cv::Mat dense(height_, width_, CV_32FC2, cv::Scalar::all(0));
  for (const FinalDepthPoint& p : points_) {
    if (p.validity == 0) continue;
    // The reference's arithmetic, to the bit: an inverse-variance weighted mean of one.
    const float precision = 1.0f / p.variance_smoothed;
    dense.at<cv::Vec2f>(p.y, p.x) = {precision * p.idepth / precision, 1.0f / precision};
  }
  return dense;
}

DepthMap FinalDepth::propagate(FramePtr new_keyframe, const SE3& new_from_this) const {
  // Propagation reads a valid hypothesis's smoothed inverse depth, its variance and validity.
  DepthMap map(keyframe_, options_);
  for (const FinalDepthPoint& p : points_)
    map.restore(p.x, p.y,
                {p.idepth, p.variance, p.idepth, p.variance_smoothed, p.validity, 0, true});
  return map.propagate(std::move(new_keyframe), new_from_this);
}

}  // namespace semap::slam
