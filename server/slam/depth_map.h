// The semi-dense inverse-depth map of one keyframe (LSD-SLAM, Engel et al. ICCV 2013 and
// ECCV 2014): at every pixel with enough gradient a Gaussian hypothesis (inverse depth and
// its variance) refined by epipolar stereo against every tracked frame with a Kalman update;
// validity counts, outlier removal, hole filling and smoothing between updates; propagation
// into the next keyframe. Inverse depths are in map units (the first keyframe's mean is 1).
#pragma once

#include <array>
#include <cstdint>
#include <cstdlib>
#include <utility>
#include <vector>

#include "core/transform.h"
#include "slam/epipolar_search.h"
#include "slam/frame.h"

namespace semap::slam {

struct DepthFilterOptions {
  StereoOptions stereo;
  // Pixels whose gradient magnitude (grey levels per pixel) is below this get no hypothesis;
  // optionally the largest in their 3x3 neighbourhood, as LSD-SLAM, so that the pixels either
  // side of an edge are matched too and a point propagated half a pixel off its edge is kept.
  float min_gradient = 5.0f;
  // Whether the neighbourhood maximum is used (true) or the pixel's own gradient: measured
  // on the synthetic handheld sequence (150 frames), the pixel's own gives 0.7 % ATE, the
  // neighbourhood 1.2 %; the neighbourhood keeps more points under fast rotation.
  bool gradient_neighbourhood = false;
  // Inverse depth search range for new hypotheses, relative to the keyframe's mean inverse
  // depth: from infinity to 1 / (0.05 x mean depth).
  float max_idepth_relative = 20.0f;
  // Variance (inverse depth^2, mean inverse depth 1) above which a hypothesis is dropped;
  // new random or hole-filled ones start at half of it.
  float max_variance = 0.25f;
  // Per observation the prior variance grows by this factor (the scene may have moved a
  // little); a failed or inconsistent observation grows it by the second.
  float success_variance_growth = 1.01f;
  float failure_variance_growth = 1.1f;
  // Validity counter: start, step up on agreement, step down on failure, cap.
  int16_t validity_initial = 5;
  int16_t validity_step_up = 5;
  int16_t validity_step_down = 5;
  int16_t validity_max = 30;
  // Neighbourhood (5x5) validity sums: below `keep` a hypothesis is an outlier; at least
  // `fill` makes an empty pixel a hole to fill.
  int validity_sum_keep = 24;
  int validity_sum_fill = 30;
  // Smoothing weight of a neighbour at distance r (pixels): 1 / (variance + this * r^2).
  float smoothing_distance_variance = 0.075f * 0.075f;
  // Agreement test: |d1 - d2|^2 <= factor * (var1 + var2), for observation and merging.
  float consistency_factor = 1.0f;
  // Propagation: the intensity change between keyframes must stay within
  // sqrt(constant + grad_factor * gradient^2) grey levels (LSD-SLAM's 40^2 and 0.5^2).
  float propagation_max_difference2 = 40.0f * 40.0f;
  float propagation_gradient_factor = 0.25f;
  // Propagated hypotheses enter the next keyframe with their variance times this, so that
  // its own observations can correct what the previous keyframe got wrong.
  float propagation_variance_growth = 1.0f;
  // Failed creations before a pixel is no longer tried.
  int8_t blacklist_after = 5;
  unsigned threads = 0;  // for observe and regularise; 0 = one per hardware thread

  // Every field, for JSON (core/json_fields.h).
  template <class Self, class Visit>
  static void fields(Self& self, Visit&& visit) {
    visit("stereo", self.stereo);
    visit("min_gradient", self.min_gradient);
    visit("gradient_neighbourhood", self.gradient_neighbourhood);
    visit("max_idepth_relative", self.max_idepth_relative);
    visit("max_variance", self.max_variance);
    visit("success_variance_growth", self.success_variance_growth);
    visit("failure_variance_growth", self.failure_variance_growth);
    visit("validity_initial", self.validity_initial);
    visit("validity_step_up", self.validity_step_up);
    visit("validity_step_down", self.validity_step_down);
    visit("validity_max", self.validity_max);
    visit("validity_sum_keep", self.validity_sum_keep);
    visit("validity_sum_fill", self.validity_sum_fill);
    visit("smoothing_distance_variance", self.smoothing_distance_variance);
    visit("consistency_factor", self.consistency_factor);
    visit("propagation_max_difference2", self.propagation_max_difference2);
    visit("propagation_gradient_factor", self.propagation_gradient_factor);
    visit("propagation_variance_growth", self.propagation_variance_growth);
    visit("blacklist_after", self.blacklist_after);
    visit("threads", self.threads);
  }
};

struct DepthHypothesis {
  float idepth = 0;  // filter state
  float variance = 0;
  float idepth_smoothed = 0;  // after regularisation: what tracking and output read
  float variance_smoothed = 0;
  int16_t validity = 0;
  int8_t failures = 0;  // failed creations (blacklisting)
  bool valid = false;
};

struct ObserveStats {
  int created = 0, updated = 0, inconsistent = 0, failed = 0;
};

class DepthMap {
 public:
  // A keyframe without finest-level gradients (a finalised one, withoutFinestGradients) makes
  // a map that can be restored and propagated, not refined.
  DepthMap(FramePtr keyframe, const DepthFilterOptions& options);

  const FramePtr& keyframe() const { return keyframe_; }
  const DepthFilterOptions& options() const { return options_; }
  int width() const { return width_; }
  int height() const { return height_; }
  const DepthHypothesis& at(int x, int y) const { return cells_[index(x, y)]; }
  const std::vector<DepthHypothesis>& cells() const { return cells_; }

  // LSD-SLAM's bootstrap: a random inverse depth in [0.5, 1.5] with a large variance at
  // every pixel with gradient.
  void initialiseRandom(uint32_t seed);
  // From a known inverse depth image (CV_32F, 0 = unknown), e.g. ground truth in tests.
  void initialiseFromIdepth(const cv::Mat& idepth, float variance);
  // Sets one hypothesis (sparse seeds from the two-view initialiser).
  void seed(int x, int y, float idepth, float variance);
  // Puts a hypothesis back as it was (FinalDepth::propagate).
  void restore(int x, int y, const DepthHypothesis& h) { cells_[index(x, y)] = h; }

  // Refines the map with `frame` (pose frame_from_keyframe, depth units of this map, the
  // frame's brightness against the keyframe).
  ObserveStats observe(const Frame& frame, const SE3& frame_from_keyframe,
                       AffineBrightness brightness = {});
  // Fills holes, removes outliers, and computes the smoothed layer.
  void regularise();
  // The next keyframe's map: every valid hypothesis moved into `new_keyframe`
  // (pose new_from_this), occlusions resolved, then regularised.
  DepthMap propagate(FramePtr new_keyframe, const SE3& new_from_this) const;
  // Multiplies every inverse depth by `factor` (variances by its square).
  void scale(float factor);

  int validCount() const;
  // Mean smoothed inverse depth over valid hypotheses; 1 if there are none.
  float meanIdepth() const;

 private:
  size_t index(int x, int y) const { return static_cast<size_t>(y) * width_ + x; }
  bool hasGradient(int x, int y) const;
  // Throws std::logic_error naming `operation` where the keyframe has no finest-level
  // gradients (withoutFinestGradients): such a map is only propagated.
  void requireGradients(const char* operation) const;
  static cv::Mat maxGradient(const cv::Mat& intensity_gradient, bool neighbourhood);
  void observePixel(const StereoPair& pair, int x, int y, float mean_idepth, ObserveStats& stats);
  // regularise()'s 5x5 window: its sums for four cells side by side; then each cell smoothed,
  // filled or dropped (`changed`: cells that appear or vanish).
  struct WindowSums {
    float validity = 0, weight = 0, weighted_idepth = 0;
  };
  // What the window reads, one plane each (idepth, variance, and validity, -1 for an empty
  // cell), so that four windows side by side are read at once.
  struct WindowPlanes {
    struct Free {
      void operator()(float* p) const { std::free(p); }
    };
    std::unique_ptr<float[], Free> values;  // 3 planes of `cells`, from malloc
    size_t cells = 0;
  };
  bool needsWindow(int x, int y) const;
  WindowPlanes windowPlanes() const;
  std::array<WindowSums, 4> sumFourWindows(const WindowPlanes& planes, int x, int y) const;
  void finishWindow(int x, int y, const WindowSums& sums,
                    std::vector<std::pair<size_t, DepthHypothesis>>& changed);

  FramePtr keyframe_;
  DepthFilterOptions options_;
  cv::Mat max_gradient_;  // CV_32F: largest gradient magnitude in each 3x3 neighbourhood
  int width_, height_;
  std::vector<DepthHypothesis> cells_;
};

}  // namespace semap::slam
