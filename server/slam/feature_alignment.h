// A keyframe-to-keyframe Sim3 from ORB matches, independent of any pose estimate: A's
// matched corners are lifted to 3-D with A's semi-dense depth, PnP with RANSAC places them
// in B, and B's own depth at the inliers gives the relative scale. Loop closure starts the
// direct Sim3 alignment from it, because after a loop the drift (several degrees) is outside
// the direct alignment's basin.
#pragma once

#include "core/transform.h"
#include "slam/keyframe.h"

namespace semap::slam {

struct FeatureAlignmentOptions {
  int features = 1000;      // ORB corners per image (OpenCV's default 500 finds too few
                            // on the keyframes' semi-dense support)
  float ratio = 0.8f;       // Lowe's test: best match clearly better than the second
  int depth_radius_px = 2;  // a corner takes the most certain inverse depth this near
  double ransac_px = 3.0;   // PnP inlier distance at full resolution
  int ransac_iterations = 200;
  int min_inliers = 25;       // fewer is not a reliable pose
  int min_scale_points = 10;  // inliers with a depth in B for the scale
};

struct FeatureAlignment {
  Sim3 b_from_a;
  int matches = 0;  // ratio-test matches with a depth in A
  int inliers = 0;  // PnP inliers among them
  bool valid = false;
};

FeatureAlignment alignByFeatures(const Keyframe& a, const Keyframe& b,
                                 const FeatureAlignmentOptions& options = {});

}  // namespace semap::slam
