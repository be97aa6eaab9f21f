// The camera from its own views: an incremental reconstruction of the self-calibration's view
// tracks at a guessed camera (the best-parallax pair of nearby views by the essential matrix,
// then each view by PnP and each track by triangulation), and a bundle adjustment that frees
// the focal length and the radial distortion with the poses and points. The principal point
// stays at the image centre and the pixels square: a video's own motion pins those poorly.
#pragma once

#include <Eigen/Core>
#include <optional>
#include <string>
#include <vector>

#include "core/camera.h"
#include "core/transform.h"
#include "slam/view_tracks.h"

namespace semap::slam {

struct ViewReconstruction {
  std::vector<std::optional<SE3>> camera_from_world;   // per view; world = `first`'s camera
  std::vector<std::optional<Eigen::Vector3d>> points;  // per track
  int first = -1, second = -1;                         // the starting pair (it fixes the gauge)
  std::string failure;                                 // why not, when empty of views
  int registered() const;
};

struct LensBundleOptions {
  // Radial coefficients estimated: 0 (focal length only), 1 (k1) or 2 (k1, k2).
  int radial_coefficients = 1;
  int iterations = 200;
  double huber_px = 1.0;
  double outlier_px = 3.0;  // observations farther than this after the first solve are dropped
  double min_fov_deg = 20, max_fov_deg = 150;  // the focal length is held between these
  // Solve again without the observations the first solve leaves unexplained, and compute the
  // covariance; without it one solve only (a quick look, as a search's starts need), its
  // figures over the observations it explains.
  bool final_pass = true;

  // Every field, for JSON (core/json_fields.h).
  template <class Self, class Visit>
  static void fields(Self& self, Visit&& visit) {
    visit("radial_coefficients", self.radial_coefficients);
    visit("iterations", self.iterations);
    visit("huber_px", self.huber_px);
    visit("outlier_px", self.outlier_px);
    visit("min_fov_deg", self.min_fov_deg);
    visit("max_fov_deg", self.max_fov_deg);
    visit("final_pass", self.final_pass);
  }
};

struct LensBundleResult {
  PinholeCamera camera;  // the estimate: fx = fy, k1 (k2) set
  double focal_std = 0;  // one standard deviation, pixels (NaN where not computable)
  double k1_std = 0, k2_std = 0;
  double rms_px = 0;  // reprojection, per coordinate, over the observations kept
  int observations = 0, points = 0, views = 0;
  double robust_cost = 0;  // Ceres's final cost per observation kept
};

// `camera` is the guess the reconstruction starts from (no distortion).
ViewReconstruction reconstructViews(const ViewTracks& tracks, const PinholeCamera& camera);

// Refines `reconstruction` in place; `camera` is the one it was made with.
LensBundleResult adjustLens(const ViewTracks& tracks, ViewReconstruction& reconstruction,
                            const PinholeCamera& camera, const LensBundleOptions& options);

}  // namespace semap::slam
