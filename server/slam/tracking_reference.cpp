#include "slam/tracking_reference.h"

#include <cmath>

namespace semap::slam {

std::shared_ptr<const TrackingReference> TrackingReference::fromDepthMap(
    const DepthMap& depth, int keyframe_id, const SE3& raw_world_from_keyframe, FramePtr keyframe,
    int finest_level) {
  auto reference = std::make_shared<TrackingReference>();
  reference->keyframe_id = keyframe_id;
  reference->raw_world_from_keyframe = raw_world_from_keyframe;
  reference->keyframe = keyframe ? std::move(keyframe) : depth.keyframe();
  reference->mean_idepth = depth.meanIdepth();

  // Dense per-level sums: inverse variance, inverse-variance-weighted inverse depth, count.
  int width = depth.width(), height = depth.height();
  std::vector<float> precision(static_cast<size_t>(width) * height, 0.0f);
  std::vector<float> weighted(precision.size(), 0.0f);
  std::vector<int> count(precision.size(), 0);
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x) {
      const DepthHypothesis& h = depth.at(x, y);
      // Hole-filled guesses (validity 0) are search priors for the filter, not measurements.
      if (!h.valid || h.validity == 0) continue;
      const size_t i = static_cast<size_t>(y) * width + x;
      precision[i] = 1.0f / h.variance_smoothed;
      weighted[i] = precision[i] * h.idepth_smoothed;
      count[i] = 1;
    }

  for (int level = 0; level < kPyramidLevels; ++level) {
    if (level > 0) {
      const int half_width = width / 2, half_height = height / 2;
      std::vector<float> p(static_cast<size_t>(half_width) * half_height, 0.0f);
      std::vector<float> w(p.size(), 0.0f);
      std::vector<int> c(p.size(), 0);
      for (int y = 0; y < half_height; ++y)
        for (int x = 0; x < half_width; ++x) {
          const size_t o = static_cast<size_t>(y) * half_width + x;
          for (int dy = 0; dy < 2; ++dy)
            for (int dx = 0; dx < 2; ++dx) {
              const size_t i = static_cast<size_t>(2 * y + dy) * width + 2 * x + dx;
              p[o] += precision[i];
              w[o] += weighted[i];
              c[o] += count[i];
            }
        }
      precision.swap(p);
      weighted.swap(w);
      count.swap(c);
      width = half_width;
      height = half_height;
    }
    if (level < finest_level) continue;
    const cv::Mat& image = depth.keyframe()->pyramid.level(level).image;
    const cv::Mat& gradient = depth.keyframe()->pyramid.level(level).intensity_gradient;
    auto& points = reference->levels[static_cast<size_t>(level)];
    // The tracker samples gradients one pixel around each point.
    for (int y = 1; y < height - 1; ++y)
      for (int x = 1; x < width - 1; ++x) {
        const size_t i = static_cast<size_t>(y) * width + x;
        if (count[i] == 0) continue;
        // Harmonic mean of the children's variances: no credit for averaging neighbours,
        // which are correlated.
        const float idepth = weighted[i] / precision[i];
        const float variance = static_cast<float>(count[i]) / precision[i];
        const cv::Vec3f g = gradient.at<cv::Vec3f>(y, x);
        points.push_back({static_cast<float>(x), static_cast<float>(y), idepth, variance,
                          image.at<float>(y, x), std::sqrt(g[1] * g[1] + g[2] * g[2])});
      }
  }
  return reference;
}

cv::Mat TrackingReference::denseLevel(int level) const {
  const cv::Mat& image = keyframe->pyramid.level(level).image;
  cv::Mat dense(image.rows, image.cols, CV_32FC2, cv::Scalar::all(0));
  for (const ReferencePoint& p : levels[static_cast<size_t>(level)])
    dense.at<cv::Vec2f>(static_cast<int>(p.y), static_cast<int>(p.x)) = {p.idepth, p.variance};
  return dense;
}

}  // namespace semap::slam
