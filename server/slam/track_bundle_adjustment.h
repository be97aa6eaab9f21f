// Bundle adjustment of point tracks for the initialiser: given tracks seen in every frame
// since a reference frame (which is the origin), refine all frames' poses and each track's
// inverse depth in the reference by minimising reprojection error (Huber), with Ceres. Poses
// of the in-between frames start from PnP on the triangulated points.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "core/camera.h"
#include "core/transform.h"

namespace semap::slam {

struct TrackBundleResult {
  std::vector<bool> inlier;  // per track: reprojection within the limit in every frame
  int inliers = 0;
  double rms_px = 0;  // over inlier tracks and frames
};

// observations[f][k]: track k in frame f (frame 0 = reference). `last_from_reference` and
// `idepths` (one per track, updated in place) are the two-view start. `poses` receives
// frame_from_reference per frame (the reference's is the identity). The scale is fixed by
// holding one inverse depth constant.
TrackBundleResult adjustTrackBundle(const PinholeCamera& camera,
                                    const std::vector<std::vector<Eigen::Vector2d>>& observations,
                                    const SE3& last_from_reference, std::vector<double>& idepths,
                                    double max_reprojection_px, int iterations,
                                    std::vector<SE3>* poses);

}  // namespace semap::slam
