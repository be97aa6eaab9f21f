// Pose-graph optimisation over Sim3 with Ceres: keyframe poses world_from_keyframe as
// (translation, quaternion, log scale), relative Sim3 measurements as edges, the first pose
// fixed (the gauge; monocular maps have seven free dimensions: pose and scale).
#pragma once

#include <map>
#include <vector>

#include "core/transform.h"

namespace semap::slam {

struct PoseGraphEdge {
  int a = -1, b = -1;
  Sim3 a_from_b;  // measured
  // Standard deviations of the residual: translation (in a's depth units), rotation (rad),
  // log scale.
  double sigma_translation = 0.01, sigma_rotation = 0.005, sigma_scale = 0.01;
};

struct PoseGraphSummary {
  double initial_cost = 0, final_cost = 0;
  int iterations = 0;
};

// Optimises `poses` (keyframe id -> world_from_keyframe) in place; `fixed` is held constant.
PoseGraphSummary optimisePoseGraph(std::map<int, Sim3>& poses,
                                   const std::vector<PoseGraphEdge>& edges, int fixed,
                                   int max_iterations);

}  // namespace semap::slam
