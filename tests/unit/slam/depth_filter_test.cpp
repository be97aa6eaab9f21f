// The depth filter with true poses: starting from nothing, ten frames make most selected
// pixels converge to the true inverse depth, and the fused depth is nearly unbiased;
// propagation carries depth to the next keyframe, from a finalised keyframe's depth too, and
// a finalised keyframe's slimmer forms hold what its whole ones do.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstring>
#include <iostream>
#include <random>
#include <stdexcept>

#include "slam/depth_map.h"
#include "slam/final_depth.h"
#include "slam/tracking_reference.h"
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
// Cells that differ in what propagation reads and writes.
size_t differingCells(const DepthMap& a, const DepthMap& b) {
  if (a.cells().size() != b.cells().size()) return std::max(a.cells().size(), b.cells().size());
  size_t differing = 0;
  for (size_t i = 0; i < a.cells().size(); ++i) {
    const DepthHypothesis &x = a.cells()[i], &y = b.cells()[i];
    differing += x.valid != y.valid || x.idepth != y.idepth || x.variance != y.variance ||
                 x.idepth_smoothed != y.idepth_smoothed || x.validity != y.validity;
  }
  return differing;
}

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
  EXPECT_EQ(differingCells(whole, final_depth.propagate(next.frame, next_from_key)), 0u);
  EXPECT_GT(whole.validCount(), 500);
}

// The archive keeps a keyframe's frame without its finest gradients: its depth still
// propagates to the cell, into a new keyframe given without them too, and a map of it
// refuses to be refined (it would read them).
TEST(DepthFilter, AFinalisedKeyframeWithoutFinestGradientsPropagatesTheSame) {
  const synthetic::SyntheticViews views(30, "handheld", "indoor", /*reduced=*/true);
  const synthetic::RenderedView key = views.view(0);
  const DepthMap depth = refinedWithTruePoses(views, 0, 4);
  const FramePtr slim = withoutFinestGradients(*depth.keyframe());
  ASSERT_TRUE(depth.keyframe()->pyramid.hasFinestGradient());
  ASSERT_FALSE(slim->pyramid.hasFinestGradient());
  EXPECT_EQ(slim->pyramid.level(0).image.data, depth.keyframe()->grey().data);  // shared

  const synthetic::RenderedView next = views.view(8);
  const SE3 next_from_key = next.world_from_camera.inverse() * key.world_from_camera;
  const FramePtr next_slim = withoutFinestGradients(*next.frame);
  const FramePtr next_again = withFinestGradients(next_slim);
  EXPECT_EQ(withFinestGradients(next.frame), next.frame);  // already there: the same frame
  EXPECT_EQ(cv::norm(next_again->pyramid.level(0).intensity_gradient,
                     next.frame->pyramid.level(0).intensity_gradient, cv::NORM_INF),
            0);
  const DepthMap whole = depth.propagate(next.frame, next_from_key);
  EXPECT_EQ(differingCells(whole, FinalDepth(depth, slim).propagate(next_again, next_from_key)),
            0u);
  EXPECT_GT(whole.validCount(), 500);

  DepthMap restored(slim, depth.options());
  EXPECT_THROW(restored.observe(*next.frame, next_from_key), std::logic_error);
  EXPECT_THROW(restored.regularise(), std::logic_error);
}

// A finalised keyframe's reference leaves out the levels nothing aligns it at; the levels it
// keeps, and its depth as an image for the feature alignment, are those of the whole one.
TEST(DepthFilter, AFinalisedReferenceKeepsTheWholeOnesCoarseLevelsAndDepth) {
  const synthetic::SyntheticViews views(30, "handheld", "indoor", /*reduced=*/true);
  const DepthMap depth = refinedWithTruePoses(views, 0, 4);
  const FramePtr slim = withoutFinestGradients(*depth.keyframe());
  const ReferencePtr whole = TrackingReference::fromDepthMap(depth, 0, SE3());
  const ReferencePtr kept = TrackingReference::fromDepthMap(depth, 0, SE3(), slim, 2);
  EXPECT_EQ(kept->keyframe, slim);
  EXPECT_TRUE(kept->levels[0].empty());
  EXPECT_TRUE(kept->levels[1].empty());
  for (int level = 2; level < kPyramidLevels; ++level) {
    const auto& a = whole->levels[static_cast<size_t>(level)];
    const auto& b = kept->levels[static_cast<size_t>(level)];
    ASSERT_EQ(a.size(), b.size()) << "level " << level;
    ASSERT_FALSE(a.empty());
    EXPECT_EQ(std::memcmp(a.data(), b.data(), a.size() * sizeof(ReferencePoint)), 0);
    EXPECT_EQ(cv::norm(whole->denseLevel(level), kept->denseLevel(level), cv::NORM_INF), 0);
  }
  const cv::Mat reference_depth = whole->denseLevel(0);
  const cv::Mat final_depth = FinalDepth(depth, slim).denseIdepth();
  EXPECT_GT(cv::countNonZero(final_depth.reshape(1)), 2000);
  EXPECT_EQ(cv::norm(reference_depth, final_depth, cv::NORM_INF), 0);
}

// Regularisation against the rule written out cell by cell: on a map of random hypotheses
// (every pixel with gradient, so only the blacklist keeps an empty cell from filling), each
// cell smoothed over the consistent valid cells of its 5x5 window, filled where its window is
// valid enough, dropped where it is isolated, as the map was before the pass.
TEST(DepthFilter, RegularisationMatchesTheRuleCellByCell) {
  const synthetic::SyntheticViews views(1, "handheld", "indoor", true);
  DepthFilterOptions options;
  options.min_gradient = 0;
  DepthMap depth(views.view(0).frame, options);
  std::mt19937 rng(11);
  std::uniform_real_distribution<float> unit(0, 1);
  for (int y = 0; y < depth.height(); ++y)
    for (int x = 0; x < depth.width(); ++x) {
      DepthHypothesis h;
      // Dense bands and sparse ones, where cells are isolated.
      h.valid = unit(rng) < (x / 40 % 2 == 0 ? 0.7f : 0.1f);
      // Two surfaces, so that some neighbours are consistent and some are not.
      h.idepth = (unit(rng) < 0.5f ? 0.5f : 1.0f) + 0.05f * unit(rng);
      h.variance = 1e-4f + 2e-3f * unit(rng);
      h.idepth_smoothed = -1;  // what a cell left alone keeps
      h.variance_smoothed = -1;
      h.validity = static_cast<int16_t>((unit(rng) < 0.8f ? 6 : 31) * unit(rng));
      h.failures = static_cast<int8_t>(8 * unit(rng));
      depth.restore(x, y, h);
    }
  const std::vector<DepthHypothesis> before = depth.cells();
  depth.regularise();

  constexpr int kBorder = 3, kRadius = 2;
  int smoothed = 0, filled = 0, dropped = 0;
  for (int y = 0; y < depth.height(); ++y)
    for (int x = 0; x < depth.width(); ++x) {
      const DepthHypothesis& c = before[static_cast<size_t>(y * depth.width() + x)];
      DepthHypothesis expected = c;
      const bool inside = x >= kBorder && y >= kBorder && x < depth.width() - kBorder &&
                          y < depth.height() - kBorder;
      if (inside && (c.valid || c.failures < options.blacklist_after)) {
        int validity = 0;
        float weight = 0, weighted = 0;
        for (int dy = -kRadius; dy <= kRadius; ++dy)
          for (int dx = -kRadius; dx <= kRadius; ++dx) {
            const DepthHypothesis& n =
                before[static_cast<size_t>((y + dy) * depth.width() + x + dx)];
            if (!n.valid) continue;
            validity += n.validity;
            const float difference = n.idepth - c.idepth;
            if (c.valid &&
                difference * difference > options.consistency_factor * (n.variance + c.variance))
              continue;
            const float w = 1.0f / (n.variance + options.smoothing_distance_variance *
                                                     static_cast<float>(dx * dx + dy * dy));
            weight += w;
            weighted += w * n.idepth;
          }
        if (c.valid && validity < options.validity_sum_keep) {
          expected.valid = false;
          ++dropped;
        } else if (c.valid) {
          expected.idepth_smoothed = weighted / weight;
          expected.variance_smoothed = c.variance;
          ++smoothed;
        } else if (validity >= options.validity_sum_fill) {
          const float variance = 0.5f * options.max_variance;
          expected = {weighted / weight, variance, weighted / weight, variance, 0,
                      c.failures,        true};
          ++filled;
        }
      }
      const DepthHypothesis& h = depth.at(x, y);
      ASSERT_EQ(h.valid, expected.valid) << x << ", " << y;
      ASSERT_EQ(h.idepth, expected.idepth) << x << ", " << y;
      ASSERT_EQ(h.variance, expected.variance) << x << ", " << y;
      ASSERT_EQ(h.idepth_smoothed, expected.idepth_smoothed) << x << ", " << y;
      ASSERT_EQ(h.variance_smoothed, expected.variance_smoothed) << x << ", " << y;
      ASSERT_EQ(h.validity, expected.validity) << x << ", " << y;
      ASSERT_EQ(h.failures, expected.failures) << x << ", " << y;
    }
  std::cout << "regularisation: " << smoothed << " smoothed, " << filled << " filled, " << dropped
            << " dropped\n";
  EXPECT_GT(smoothed, 1000);
  EXPECT_GT(filled, 100);
  EXPECT_GT(dropped, 100);
}

}  // namespace
}  // namespace semap::slam
