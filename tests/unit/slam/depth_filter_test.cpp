// The depth filter with true poses: starting from nothing, ten frames make most selected
// pixels converge to the true inverse depth; propagation carries depth to the next keyframe.
#include <gtest/gtest.h>

#include "slam/depth_map.h"
#include "slam_fixture.h"

namespace semap::slam {
namespace {

struct DepthAccuracy {
  int selected = 0, valid = 0, within = 0;
};

DepthAccuracy accuracy(const DepthMap& depth, const cv::Mat& true_depth, double scale,
                       double tolerance) {
  DepthAccuracy a;
  for (int y = 0; y < depth.height(); ++y)
    for (int x = 0; x < depth.width(); ++x) {
      const DepthHypothesis& h = depth.at(x, y);
      const float z = true_depth.at<float>(y, x);
      // Selected: confirmed by observation (hole-filled guesses are only search priors).
      if (!h.valid || h.validity == 0 || !(z > 0)) continue;
      ++a.valid;
      const double truth = scale / z;
      if (std::abs(h.idepth_smoothed - truth) <= tolerance * truth) ++a.within;
    }
  return a;
}

TEST(DepthFilter, ConvergesWithTruePosesWithinTenFrames) {
  const synthetic::SyntheticViews views(60);
  const synthetic::RenderedView key = views.view(0);
  DepthMap depth(key.frame, DepthFilterOptions{});
  for (int i = 1; i <= 10; ++i) {
    const synthetic::RenderedView v = views.view(i);
    depth.observe(*v.frame, v.world_from_camera.inverse() * key.world_from_camera);
    depth.regularise();
  }
  const DepthAccuracy a = accuracy(depth, key.depth, 1.0, 0.05);
  int gradient_pixels = 0;
  const cv::Mat& g = key.frame->pyramid.level(0).intensity_gradient;
  for (int y = 3; y < g.rows - 3; ++y)
    for (int x = 3; x < g.cols - 3; ++x) {
      const cv::Vec3f v = g.at<cv::Vec3f>(y, x);
      if (v[1] * v[1] + v[2] * v[2] >= 25) ++gradient_pixels;
    }
  std::cout << "valid " << a.valid << " of " << gradient_pixels
            << " gradient pixels, within 5 %: " << a.within << " ("
            << 100.0 * a.within / std::max(1, a.valid) << " %)\n";
  EXPECT_GT(a.valid, gradient_pixels / 3);
  EXPECT_GE(a.within, 0.8 * a.valid);
}

}  // namespace
}  // namespace semap::slam
