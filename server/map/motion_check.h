// Which of a keyframe's points the geometry shows to be moving. A static point seen from
// another keyframe either lies where that keyframe measured a surface (support), hides
// behind a nearer surface (occlusion), or falls where the keyframe measured nothing. A
// point that the other keyframe *looked through* — it measured a surface behind the point
// at the point's pixel, and nothing at the point's depth or in front of it — was not there
// when that keyframe was taken: its object moved (a free-space violation). Points with such
// violations and no support are dynamic.
//
// Semi-dense keyframes measure depth only where the image has gradient, so each test looks
// at the pixels within `radius` of the projection; the tolerance combines both inverse
// depths' uncertainties.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <opencv2/core.hpp>
#include <span>
#include <vector>

#include "core/camera.h"
#include "core/transform.h"

namespace semap::map {

// A keyframe's inverse depth as a test view.
struct DepthView {
  Sim3 world_from_camera;
  PinholeCamera camera;
  cv::Mat inverse_depth;  // CV_32F; <= 0 where unknown
  cv::Mat sigma;          // CV_32F, standard deviation of the inverse depth
};

struct MotionCheckOptions {
  int radius = 2;          // pixels around the projection that are searched
  float sigmas = 3.0f;     // agreement tolerance in combined standard deviations
  int min_violations = 1;  // views that looked through the point
  // Largest share of the point's own inverse depth taken as its uncertainty when the point
  // carries none.
  float point_relative_sigma = 0.1f;

  void validate() const;  // throws std::invalid_argument

  // Every field, for JSON (core/json_fields.h).
  template <class Self, class Visit>
  static void fields(Self& self, Visit&& visit) {
    visit("radius", self.radius);
    visit("sigmas", self.sigmas);
    visit("min_violations", self.min_violations);
    visit("point_relative_sigma", self.point_relative_sigma);
  }
};

// One keyframe point to test: its position in its keyframe's frame and the relative
// standard deviation of its inverse depth (0 = unknown: options.point_relative_sigma).
struct TestedPoint {
  Eigen::Vector3f position;
  float relative_sigma = 0;
};

struct MotionVerdict {
  uint16_t supports = 0, violations = 0;
  bool dynamic = false;
};

// The verdict on each point of the keyframe at `world_from_keyframe`, against `views`.
std::vector<MotionVerdict> checkMotion(std::span<const TestedPoint> points,
                                       const Sim3& world_from_keyframe,
                                       std::span<const DepthView> views,
                                       const MotionCheckOptions& options = {});

}  // namespace semap::map
