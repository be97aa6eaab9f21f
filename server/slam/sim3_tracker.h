// Direct Sim3 alignment between two keyframes (LSD-SLAM's keyframe-to-keyframe constraint):
// the similarity that maps keyframe A's semi-dense points into keyframe B minimising both the
// photometric error in B's image and the inverse-depth error against B's own depth map, so
// that the relative scale (monocular scale drift) is observable. Gauss-Newton with LM damping,
// coarse to fine, Huber weights on variance-normalised residuals.
#pragma once

#include <array>

#include "core/transform.h"
#include "slam/tracking_reference.h"

namespace semap::slam {

struct Sim3TrackerOptions {
  int coarsest_level = 4;
  int finest_level = 2;  // keyframe constraints need no finer level
  std::array<int, kPyramidLevels> max_iterations = {5, 20, 50, 100, 100};
  float pixel_noise = 4.0f;
  float huber = 3.0f;
  int min_points = 50;

  // Every field, for JSON (core/json_fields.h).
  template <class Self, class Visit>
  static void fields(Self& self, Visit&& visit) {
    visit("coarsest_level", self.coarsest_level);
    visit("finest_level", self.finest_level);
    visit("max_iterations", self.max_iterations);
    visit("pixel_noise", self.pixel_noise);
    visit("huber", self.huber);
    visit("min_points", self.min_points);
  }
};

struct Sim3Result {
  Sim3 b_from_a;
  float photometric_quality = 0;        // share of good photometric residuals
  float depth_quality = 0;              // share of good depth residuals among those with depth
  int depth_points = 0;                 // points that found a depth in B
  Matrix7d hessian = Matrix7d::Zero();  // at the finest level, for the edge's information
  bool valid = false;
};

Sim3Result trackSim3(const TrackingReference& a, const TrackingReference& b,
                     const Sim3& initial_b_from_a, const Sim3TrackerOptions& options);

}  // namespace semap::slam
