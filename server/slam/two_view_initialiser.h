// The first keyframe's depth from two views, where LSD-SLAM's random-depth bootstrap fails
// its users most: corners (FAST-style, Shi-Tomasi scored) in a reference frame, followed
// frame to frame with pyramidal Lucas-Kanade (sub-pixel, checked forward and backward); while
// the rotation-compensated parallax is small (the camera only turned) it waits and says so;
// once there is enough translation, an essential matrix (RANSAC) gives the relative pose and
// triangulation the sparse depths. A reference that loses its overlap is replaced.
#pragma once

#include <Eigen/Core>
#include <opencv2/core.hpp>
#include <vector>

#include "core/transform.h"
#include "slam/frame.h"

namespace semap::slam {

struct InitialiserOptions {
  int features = 1000;  // corners in the reference frame
  // Corners weaker than this share of the strongest are not kept (low: synthetic and
  // indoor textures have few strong corners, and tracking checks the weak ones anyway).
  double corner_quality = 0.001;
  // Corners closer than this (pixels) are not both kept: spread them over the image.
  double min_corner_distance = 8.0;
  // A track is kept when following it back lands within this of where it came from (px).
  float max_forward_backward_px = 0.5f;
  // Fewer tracks than this with the reference: it has lost the overlap; start again.
  int min_matches = 80;
  // Median rotation-compensated parallax needed, as a share of the image width. The
  // initialiser waits for `good_parallax` (2 % = 13 px at 640) while the reference's view
  // lasts; once fewer than `min_track_survival` of its tracks are still followed (the
  // camera pans away) it settles for `min_parallax` (0.3 % = 2 px). On the synthetic orbit
  // (rotation and translation trade off there) 2 px gave rotations 13 % too large and an
  // early map with 19 % of points within 5 % of the truth; 13 px gave 0.2 % and 95 %.
  float good_parallax = 0.02f;
  float min_parallax = 0.003f;
  float min_track_survival = 0.6f;
  float ransac_threshold_px = 0.75f;  // sub-pixel tracks allow a tight threshold
  // Triangulated points that pass (positive depth in both views, reprojection < 2 px,
  // triangulation angle above min_angle_deg) needed for success.
  int min_points = 50;
  float max_reprojection_px = 2.0f;
  float min_angle_deg = 0.1f;
  int bundle_iterations = 30;  // Ceres, over all frames since the reference

  // Every field, for JSON (core/json_fields.h).
  template <class Self, class Visit>
  static void fields(Self& self, Visit&& visit) {
    visit("features", self.features);
    visit("corner_quality", self.corner_quality);
    visit("min_corner_distance", self.min_corner_distance);
    visit("max_forward_backward_px", self.max_forward_backward_px);
    visit("min_matches", self.min_matches);
    visit("good_parallax", self.good_parallax);
    visit("min_parallax", self.min_parallax);
    visit("min_track_survival", self.min_track_survival);
    visit("ransac_threshold_px", self.ransac_threshold_px);
    visit("min_points", self.min_points);
    visit("max_reprojection_px", self.max_reprojection_px);
    visit("min_angle_deg", self.min_angle_deg);
    visit("bundle_iterations", self.bundle_iterations);
  }
};

enum class InitialiserStatus {
  kNeedMore,               // reference just set, or too few features
  kWaitingForTranslation,  // matches fine, parallax too small (rotation only)
  kReferenceReset,         // the overlap was lost; this frame is the new reference
  kFailed,                 // enough parallax but the geometry did not verify; keeps trying
  kSucceeded,
};

const char* statusName(InitialiserStatus status);

struct TwoViewResult {
  FramePtr reference, current;
  SE3 current_from_reference;  // |translation| = 1 (monocular: scale is free)
  // Every frame from the reference to the current one with its pose (same scale), refined
  // with the depths by bundle adjustment over all their tracks.
  std::vector<std::pair<FramePtr, SE3>> frames_from_reference;
  // Per frame of `frames_from_reference`: whether its parallax reached min_parallax, so that
  // its pose is good for stereo (with less, the bundle's translation is poorly determined:
  // on the synthetic handheld start, lengths 2-11 % off at 1-2 px).
  std::vector<bool> stereo;
  double reprojection_rms_px = 0;
  std::vector<Eigen::Vector2f> pixels;  // in the reference frame
  std::vector<float> idepths;           // of those pixels, same scale as the translation
  float parallax_px = 0;                // median rotation-compensated parallax
  int inliers = 0;
};

class TwoViewInitialiser {
 public:
  explicit TwoViewInitialiser(const InitialiserOptions& options);

  InitialiserStatus addFrame(const FramePtr& frame, TwoViewResult* result);
  const FramePtr& reference() const { return reference_; }
  float lastParallaxPx() const { return last_parallax_px_; }
  // Forgets the reference and the frames since, with their images: the next frame starts
  // again. Once a map is made from a result, so that those frames do not live as long as
  // the tracker (each holds its image pyramids).
  void reset();

 private:
  void setReference(const FramePtr& frame, const cv::Mat& grey);

  InitialiserOptions options_;
  FramePtr reference_;
  // The live tracks: positions_[f][i] is track i in frames_[f] (f = 0 is the reference).
  std::vector<FramePtr> frames_;
  std::vector<std::vector<cv::Point2f>> positions_;
  cv::Mat previous_grey_;           // CV_8U, the last frame the tracks were followed into
  std::vector<float> parallax_px_;  // per frame of frames_, at the time it came
  size_t first_tracks_ = 0;         // tracks followed into the frame after the reference
  float last_parallax_px_ = 0;
};

// Rotation-only fit between matched bearing vectors (orthogonal Procrustes) and the median
// angle that rotation leaves unexplained, in radians. Pure rotation gives ~0 whatever the
// scene; translation gives parallax (a plane included). Exposed for tests.
double rotationCompensatedParallax(const std::vector<Eigen::Vector3d>& from,
                                   const std::vector<Eigen::Vector3d>& to);

}  // namespace semap::slam
