// Poses from ORB matches, independent of any pose estimate: a keyframe's matched corners
// are lifted to 3-D with its semi-dense depth and PnP with RANSAC places them in the other
// image. Between two keyframes, B's own depth at the inliers gives the relative scale (a
// Sim3): loop closure starts the direct Sim3 alignment from it, because after a loop the
// drift (several degrees) is outside the direct alignment's basin. Against a frame it gives
// the frame's pose: relocalisation after loss, where the last pose says nothing.
#pragma once

#include <opencv2/core.hpp>
#include <vector>

#include "core/camera.h"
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

  // Every field, for JSON (core/json_fields.h).
  template <class Self, class Visit>
  static void fields(Self& self, Visit&& visit) {
    visit("features", self.features);
    visit("ratio", self.ratio);
    visit("depth_radius_px", self.depth_radius_px);
    visit("ransac_px", self.ransac_px);
    visit("ransac_iterations", self.ransac_iterations);
    visit("min_inliers", self.min_inliers);
    visit("min_scale_points", self.min_scale_points);
  }
};

struct FeatureAlignment {
  Sim3 b_from_a;
  int matches = 0;  // ratio-test matches with a depth in A
  int inliers = 0;  // PnP inliers among them
  bool valid = false;
};

FeatureAlignment alignByFeatures(const Keyframe& a, const Keyframe& b,
                                 const FeatureAlignmentOptions& options = {});

// ORB corners and their descriptors in one image.
struct OrbFeatures {
  std::vector<cv::KeyPoint> keypoints;
  cv::Mat descriptors;
};
OrbFeatures detectOrb(const Frame& frame, int count);

// Where a frame is relative to a keyframe, from ORB matches lifted with the keyframe's
// depth and PnP with RANSAC, with no prior pose: relocalisation anywhere in the map.
struct FeaturePlacement {
  SE3 frame_from_keyframe;  // in the keyframe's depth units
  int matches = 0;          // ratio-test matches with a depth in the keyframe
  int inliers = 0;
  bool valid = false;
};
FeaturePlacement placeByFeatures(const Keyframe& keyframe, const OrbFeatures& keyframe_features,
                                 const OrbFeatures& frame_features,
                                 const PinholeCamera& frame_camera,
                                 const FeatureAlignmentOptions& options = {});

}  // namespace semap::slam
