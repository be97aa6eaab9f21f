// Keyframe depth against ground truth: how far the semi-dense depth of a SLAM run is from
// the true depth images of a synthetic or RGB-D sequence, keyframe by keyframe. A monocular
// map has an arbitrary scale, so each keyframe gets its own scale (the median ratio of true
// to estimated depth); how that scale wanders from keyframe to keyframe is the scale drift
// that a trajectory's ATE only shows indirectly, and the share of points within a few
// percent of the truth after their keyframe's scale is the depth's accuracy.
#pragma once

#include <nlohmann/json_fwd.hpp>
#include <opencv2/core.hpp>
#include <vector>

#include "core/camera.h"
#include "core/transform.h"

namespace semap::eval {

struct KeyframeDepthInput {
  int id = -1;
  double t_s = 0;
  SE3 world_from_keyframe;              // rigid: the points carry the map's scale
  std::vector<Eigen::Vector3d> points;  // the keyframe's points, world frame
  cv::Mat true_depth;                   // CV_32F metres along the optical axis, 0 = none
};

struct KeyframeDepthError {
  int id = -1;
  double t_s = 0;
  int points = 0;    // of the keyframe
  int compared = 0;  // inside the image, in front of the camera, with a true depth
  double scale = 0;  // median true / estimated depth (0 when nothing was compared)
  double within_2_percent = 0, within_5_percent = 0;  // shares of `compared`, after `scale`
};

struct DepthEvaluation {
  std::vector<KeyframeDepthError> keyframes;
  // Over the keyframes that compared points: the last scale over the first, and the
  // largest over the smallest (1 = no drift).
  double scale_drift = 1, scale_spread = 1;
  double within_5_percent = 0;  // over every compared point, each after its keyframe's scale

  nlohmann::json toJson() const;
};

// `camera` is the keyframes' (rectified) camera; every true depth image must have its size.
// Throws std::invalid_argument otherwise, or for a depth image that is not CV_32F.
DepthEvaluation evaluateKeyframeDepth(const std::vector<KeyframeDepthInput>& keyframes,
                                      const PinholeCamera& camera);

}  // namespace semap::eval
