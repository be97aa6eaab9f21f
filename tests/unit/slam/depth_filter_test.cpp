// The depth filter with true poses: starting from nothing, ten frames make most selected
// pixels converge to the true inverse depth, and the fused depth is nearly unbiased;
// propagation carries depth to the next keyframe, from a finalised keyframe's depth too.
#include <gtest/gtest.h>

#include <algorithm>
#include <iostream>

#include "slam/depth_map.h"
#include "slam/final_depth.h"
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

// The depth filter of view `key_index`, refined with true poses by the `frames` views after it.
DepthMap refinedWithTruePoses(const synthetic::SyntheticViews& views, int key_index, int frames) {
  const synthetic::RenderedView key = views.view(key_index);
  DepthMap depth(key.frame, DepthFilterOptions{});
  for (int i = 1; i <= frames; ++i) {
    const synthetic::RenderedView v = views.view(key_index + i);
    depth.observe(*v.frame, v.world_from_camera.inverse() * key.world_from_camera);
    depth.regularise();
  }
  return depth;
}

TEST(DepthFilter, ConvergesWithTruePosesWithinTenFrames) {
  const synthetic::SyntheticViews views(60);
  const synthetic::RenderedView key = views.view(0);
  const DepthMap depth = refinedWithTruePoses(views, 0, 10);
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

// A bias in the fused inverse depth is a scale drift of the whole SLAM: each keyframe's new
// points come out a little nearer or farther than the propagated ones. Measured with true
// poses over 25 frames of a tiled wall (the handheld sequence's frames 143-168): the median
// estimate 0.7 % too near, the points within 5 % of the truth 0.48 % too near on average
// (README, SLAM: why the search stretch is not widened).
TEST(DepthFilter, FusedInverseDepthIsNearlyUnbiasedWithTruePoses) {
  const int key_index = 143, frames = synthetic::kSanitized ? 4 : 25;
  const synthetic::SyntheticViews views(key_index + frames + 1, "handheld", "indoor",
                                        synthetic::kSanitized);
  const synthetic::RenderedView key = views.view(key_index);
  const DepthMap depth = refinedWithTruePoses(views, key_index, frames);
  std::vector<double> ratios;  // estimated over true inverse depth
  for (int y = 0; y < depth.height(); ++y)
    for (int x = 0; x < depth.width(); ++x) {
      const DepthHypothesis& h = depth.at(x, y);
      const float z = key.depth.at<float>(y, x);
      if (h.valid && h.validity > 0 && z > 0) ratios.push_back(h.idepth_smoothed * z);
    }
  ASSERT_FALSE(ratios.empty());
  std::sort(ratios.begin(), ratios.end());
  const double median = ratios[ratios.size() / 2];
  double inlier_sum = 0;
  int inliers = 0;
  for (const double r : ratios)
    if (std::abs(r - 1) < 0.05) {
      inlier_sum += r;
      ++inliers;
    }
  const double inlier_mean = inlier_sum / std::max(1, inliers);
  std::cout << ratios.size() << " points, median estimated / true inverse depth " << median
            << ", mean within 5 % " << inlier_mean << " (" << inliers << " points)\n";
  if (synthetic::kSanitized) return;  // four half-size frames: too little baseline to judge
  EXPECT_NEAR(median, 1.0, 0.01);
  EXPECT_NEAR(inlier_mean, 1.0, 0.006);
}

// A finalised keyframe keeps only its valid hypotheses (FinalDepth); relocalising against it
// propagates them into the new keyframe exactly as its whole filter would have.
TEST(DepthFilter, AFinalDepthPropagatesAsItsWholeFilter) {
  const synthetic::SyntheticViews views(30, "handheld", "indoor", /*reduced=*/true);
  const synthetic::RenderedView key = views.view(0);
  const DepthMap depth = refinedWithTruePoses(views, 0, 4);
  const FinalDepth final_depth(depth);
  ASSERT_GT(depth.validCount(), 1000);
  EXPECT_EQ(final_depth.points().size(), static_cast<size_t>(depth.validCount()));
  const synthetic::RenderedView next = views.view(8);
  const SE3 next_from_key = next.world_from_camera.inverse() * key.world_from_camera;
  const DepthMap whole = depth.propagate(next.frame, next_from_key);
  const DepthMap kept = final_depth.propagate(next.frame, next_from_key);
  ASSERT_EQ(kept.cells().size(), whole.cells().size());
  size_t differing = 0;
  for (size_t i = 0; i < whole.cells().size(); ++i) {
    const DepthHypothesis &a = whole.cells()[i], &b = kept.cells()[i];
    differing += a.valid != b.valid || a.idepth != b.idepth || a.variance != b.variance ||
                 a.idepth_smoothed != b.idepth_smoothed || a.validity != b.validity;
  }
  EXPECT_EQ(differing, 0u);
  EXPECT_GT(whole.validCount(), 500);
}

}  // namespace
}  // namespace semap::slam
