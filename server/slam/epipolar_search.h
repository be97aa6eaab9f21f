// Stereo along the epipolar line (LSD-SLAM's semi-dense depth, Engel et al. ICCV 2013): for a
// keyframe pixel, find its match in another frame of known relative pose by comparing five
// samples along the epipolar line, refine to sub-pixel, and turn the match into an inverse
// depth with a variance from the geometric and photometric disparity errors.
#pragma once

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "core/camera.h"
#include "core/transform.h"
#include "slam/affine_brightness.h"

namespace semap::slam {

struct StereoOptions {
  // Expected image noise (grey levels, 0..255 images); photometric disparity error scale.
  float pixel_noise = 4.0f;
  // Disparity error from an imperfect pose (pixels, at a gradient along the line).
  float pose_error_px = 0.5f;
  // Epipolar lines shorter than this in the keyframe (pixels) are too little baseline.
  float min_epipolar_length_px = 1.0f;
  // Squared gradient along the epipolar line below this (grey levels^2 per pixel^2): flat.
  float min_epipolar_gradient2 = 4.0f;
  // cos^2 of the angle between gradient and epipolar line below this: the line runs along an
  // edge and any position matches (LSD-SLAM's 0.3^2).
  float min_epipolar_angle2 = 0.09f;
  // The longest stretch of the line searched (pixels), centred on the prior. Short: a wider
  // window admits wrong matches that then drift the map (measured on the synthetic handheld
  // sequence: 150 frames ATE 0.7 % at 10 px, 3.6 % at 14 px, 15 % at 60 px).
  float max_search_length_px = 10.0f;
  // Five-sample SSD above this (grey levels^2) is no match (LSD-SLAM's 1300).
  float max_match_error = 1300.0f;
  // The second-best (non-adjacent) error must exceed the best by this factor.
  float min_error_ratio = 1.5f;
  // Patch scale change between the views beyond [1/x, x] (x = this) is too much distortion.
  float max_rescale = 1.4f;

  // Every field, for JSON (core/json_fields.h).
  template <class Self, class Visit>
  static void fields(Self& self, Visit&& visit) {
    visit("pixel_noise", self.pixel_noise);
    visit("pose_error_px", self.pose_error_px);
    visit("min_epipolar_length_px", self.min_epipolar_length_px);
    visit("min_epipolar_gradient2", self.min_epipolar_gradient2);
    visit("min_epipolar_angle2", self.min_epipolar_angle2);
    visit("max_search_length_px", self.max_search_length_px);
    visit("max_match_error", self.max_match_error);
    visit("min_error_ratio", self.min_error_ratio);
    visit("max_rescale", self.max_rescale);
  }
};

enum class StereoResult {
  kMatched,
  kBadGeometry,  // too short a line, flat or edge-parallel gradient, strong scale change
  kOutOfImage,   // the line leaves the frame
  kNoMatch,      // best error too big, ambiguous, or behind the camera
};

struct StereoMatch {
  float idepth = 0;
  float variance = 0;  // of the inverse depth
};

// The pair's fixed quantities, computed once per frame.
struct StereoPair {
  StereoPair(const cv::Mat& keyframe_grey, const cv::Mat& keyframe_gradient,
             const cv::Mat& frame_grey, const PinholeCamera& camera, const SE3& frame_from_keyframe,
             AffineBrightness brightness = {});

  const cv::Mat& keyframe_grey;      // CV_32F
  const cv::Mat& keyframe_gradient;  // CV_32FC3 (I, gx, gy)
  const cv::Mat& frame_grey;         // CV_32F
  PinholeCamera camera;
  Eigen::Matrix3f rotation;      // frame_from_keyframe
  Eigen::Vector3f translation;   // frame_from_keyframe, in keyframe depth units
  Eigen::Vector3f frame_centre;  // the frame's optical centre in keyframe coordinates
  AffineBrightness brightness;   // of the frame against the keyframe
};

// Where a pixel's inverse depth may lie, and where it is expected.
struct InverseDepthRange {
  float min = 0;
  float prior = 0;  // min <= prior <= max
  float max = 0;
};

// Searches the match of keyframe pixel (u, v), whose inverse depth lies in `range`.
StereoResult searchEpipolar(const StereoPair& pair, int u, int v, InverseDepthRange range,
                            const StereoOptions& options, StereoMatch* match);

}  // namespace semap::slam
