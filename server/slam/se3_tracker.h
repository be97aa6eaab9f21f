// Direct SE3 image alignment (LSD-SLAM's tracker): the pose of a new frame relative to the
// keyframe that minimises the photometric error of the keyframe's semi-dense points,
// Levenberg-Marquardt coarse to fine over the pyramid, residuals normalised by their variance
// (image noise plus the point's inverse-depth variance seen through the warp), Huber weights,
// and optionally an affine brightness change (frame = gain * keyframe + offset).
#pragma once

#include <array>

#include "core/transform.h"
#include "slam/affine_brightness.h"
#include "slam/frame.h"
#include "slam/tracking_reference.h"

namespace semap::slam {

struct TrackerOptions {
  int coarsest_level = 4;  // 1/16 resolution
  // The finest level tracked is the coarsest one at least this many pixels wide: level 1
  // (1/2 resolution) at 640 x 480, level 0 at 320 x 240. Measured on the synthetic
  // trajectories at 320 x 240 (docs/notes/slam.md), stopping at 160 pixels lost 654 of 3600
  // frames against 300 at level 0: the rooms' tiled walls repeat every 20 pixels there and
  // alias at coarser levels. At 640 x 480 level 0 adds cost for little accuracy.
  int finest_width = 320;
  // LM iterations allowed per level, finest first (LSD-SLAM's budget).
  std::array<int, kPyramidLevels> max_iterations = {5, 20, 50, 100, 100};
  float pixel_noise = 4.0f;  // grey levels, per image
  float huber = 3.0f;        // on the variance-normalised residual
  bool affine_brightness = true;
  // A prior holding the brightness to the keyframe's (gain 1, offset 0), as many residuals
  // as this fraction of the points: a gain change g - 1 counts as a residual of
  // (g - 1) * 128 grey levels, an offset as itself; with it, each keyframe starts from its
  // own brightness. Without it the gain drifts where the data hardly fix it (blur and
  // misalignment flatten the image's contrast), and tracking follows it. Measured with
  // tracking down to finest_width (docs/notes/slam.md): 0.05 cuts the frames lost on the
  // 320 x 240 handheld, fast and outward-loop clips from 300 to 168 of 1800, but the
  // 640 x 480 handheld test sequence's ATE rises from 0.79 % to 1.43 %, and frames of noise
  // pass as tracked (a gain running to its bound is what rejects them): off.
  float brightness_prior = 0.0f;
  float lambda_initial = 0.0f;        // LM damping (relative to the diagonal) at the start
  float lambda_up = 5.0f;             // after a rejected step (from 1e-3 when zero)
  float lambda_down = 0.5f;           // after an accepted one
  float converged_ratio = 0.999f;     // an accepted step that lowers the error less: converged
  float min_step = 1e-7f;             // a rejected step smaller than this ends the level
  float good_gradient_factor = 0.5f;  // pixels of misalignment a good residual may show
  // Brightness gains outside [1 / x, x] (x = this) mean the fit explained the image away
  // (a gain near 0 matches any frame, noise included): the result is not valid.
  float max_gain_change = 2.0f;
  // Points needed at a level for a meaningful alignment: a coarser level with fewer is skipped,
  // the finest with fewer makes the result not valid.
  int min_points = 50;
  // Below this correlation (TrackingResult::correlation) the frame does not show the
  // keyframe's scene: frames of noise, a covered lens. Measured: 0.9-1.0 on tracked frames of
  // the synthetic sequences, below 0.1 on uniform noise (docs/notes/slam.md).
  float min_correlation = 0.5f;

  // Every field, for JSON (core/json_fields.h).
  template <class Self, class Visit>
  static void fields(Self& self, Visit&& visit) {
    visit("coarsest_level", self.coarsest_level);
    visit("finest_width", self.finest_width);
    visit("max_iterations", self.max_iterations);
    visit("pixel_noise", self.pixel_noise);
    visit("huber", self.huber);
    visit("affine_brightness", self.affine_brightness);
    visit("brightness_prior", self.brightness_prior);
    visit("lambda_initial", self.lambda_initial);
    visit("lambda_up", self.lambda_up);
    visit("lambda_down", self.lambda_down);
    visit("converged_ratio", self.converged_ratio);
    visit("min_step", self.min_step);
    visit("good_gradient_factor", self.good_gradient_factor);
    visit("max_gain_change", self.max_gain_change);
    visit("min_points", self.min_points);
    visit("min_correlation", self.min_correlation);
  }
};

struct TrackingResult {
  SE3 frame_from_keyframe;
  AffineBrightness brightness;
  // Share of the points inside the frame whose residual is small for the keyframe's own
  // structure: |r| <= huber x image noise + good_gradient_factor x the point's keyframe
  // gradient (what a fraction of a pixel of misalignment explains). The quality used for
  // ok / weak / lost. Measured against the keyframe's gradient, not the frame's, so that a
  // frame of noise (steep gradients everywhere) cannot pass.
  float quality = 0;
  // Share of the keyframe's points that land inside the frame (keyframe decision).
  float usage = 0;
  float mean_residual = 0;  // Huber cost per point at the finest level
  int iterations = 0;
  int points = 0;  // inside the frame at the finest level
  // Pearson correlation of the keyframe's point intensities with the frame's at the finest
  // level: near 1 for a view of the same scene under any exposure, near 0 for noise.
  float correlation = 0;
  // Enough points at the finest level, a plausible gain, and at least min_correlation.
  bool valid = false;
};

// The finest level tracked for images `width` pixels wide (TrackerOptions::finest_width).
int finestTrackingLevel(const TrackerOptions& options, int width);

TrackingResult trackSE3(const TrackingReference& reference, const Frame& frame,
                        const SE3& initial_frame_from_keyframe, AffineBrightness initial,
                        const TrackerOptions& options);

// The 1 x 6 Jacobian of a pixel coordinate-weighted residual g . pi(exp(x) * p) at x = 0:
// for a frame point p (frame coordinates), image gradient (gx, gy) and focal lengths.
// Exposed for the numerical check in the tests.
Vector6d photometricJacobian(const Eigen::Vector3d& p, double gx, double gy, double fx, double fy);

}  // namespace semap::slam
