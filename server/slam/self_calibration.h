// Self-calibration: a video's focal length and radial distortion from the video itself, for
// inputs that come without a calibration. Corner tracks over its first seconds
// (slam/view_tracks.h) are reconstructed from several guessed fields of view and bundle
// adjusted with the lens free (slam/lens_bundle.h); the start that explains the tracks best
// gives the estimate. Its uncertainty is the largest of the bundle's covariance, half the
// spread of the nearly-as-good starts and half the difference between the clip's two halves
// calibrated apart (the covariance alone trusts tracks whose errors are not independent). A
// video that cannot pin the lens (the camera only turns, too few views, an uncertain
// estimate) keeps the guess, and the result says why.
#pragma once

#include <nlohmann/json_fwd.hpp>
#include <string>
#include <vector>

#include "core/camera.h"
#include "slam/frame_source.h"
#include "slam/lens_bundle.h"
#include "slam/view_tracks.h"

namespace semap::slam {

struct SelfCalibrationOptions {
  bool enabled = true;  // with no calibration given or found
  ViewTrackOptions tracks;
  LensBundleOptions bundle;
  // Horizontal fields of view the reconstruction starts from (degrees), then focal lengths
  // these shares either side of the best so far.
  std::vector<double> start_fov_deg = {35, 45, 55, 65, 75, 90, 105};
  // Each start also with these k1 (a strong barrel distortion defeats a plain start).
  std::vector<double> start_k1 = {0, -0.2};
  std::vector<double> refine_steps = {0.04, 0.015};
  int search_iterations = 40;  // of each quick bundle of the search
  unsigned threads = 0;        // for the search's starts; 0 = every core
  // Starts whose reprojection error is within this share of the best's widen the reported
  // uncertainty.
  double near_best_error = 0.05;
  int min_views = 6;
  int min_points = 50;  // a bundle with fewer, or worse reprojection, diverged
  double max_rms_px = 2.0;
  // An estimate less certain than this (one standard deviation of the focal length, as a
  // share of it) is not used. 5 %: a lens known that well still maps better than a guess that
  // is easily 30 % off, and the halves' disagreement that widens the uncertainty is wide on
  // small frames (9 % at 320 x 240 where the estimate was 0.4 % off).
  double max_focal_std = 0.05;

  // Every field, for JSON (core/json_fields.h).
  template <class Self, class Visit>
  static void fields(Self& self, Visit&& visit) {
    visit("enabled", self.enabled);
    visit("tracks", self.tracks);
    visit("bundle", self.bundle);
    visit("start_fov_deg", self.start_fov_deg);
    visit("start_k1", self.start_k1);
    visit("min_views", self.min_views);
    visit("min_points", self.min_points);
    visit("max_rms_px", self.max_rms_px);
    visit("refine_steps", self.refine_steps);
    visit("search_iterations", self.search_iterations);
    visit("threads", self.threads);
    visit("near_best_error", self.near_best_error);
    visit("max_focal_std", self.max_focal_std);
  }
};

struct SelfCalibration {
  bool estimated = false;
  std::string reason;                   // why the guess was kept, when not estimated
  PinholeCamera camera;                 // the estimate, or the guess
  double fov_deg = 0, fov_std_deg = 0;  // horizontal field of view of the pinhole
  double focal_std = 0, k1_std = 0, k2_std = 0;
  double rms_px = 0;
  int frames = 0, views = 0, points = 0, observations = 0;
  double seconds = 0;

  std::string summary() const;  // "62.1 +- 0.4 degrees (fx 402.3 +- 2.9 px), k1 -0.12 +- 0.01"
  nlohmann::json toJson() const;
};

// Reads up to options.tracks.max_frames frames from `source`; `guess` is the camera used when
// the estimate fails (its size is the input's).
SelfCalibration selfCalibrate(FrameSource& source, const PinholeCamera& guess,
                              const SelfCalibrationOptions& options);
// The same from tracks already collected (options.tracks unused).
SelfCalibration selfCalibrateFromTracks(const ViewTracks& tracks, const PinholeCamera& guess,
                                        const SelfCalibrationOptions& options);

}  // namespace semap::slam
