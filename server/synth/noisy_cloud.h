// A labelled point cloud of the synthetic room with noisy class probabilities, as the CRF
// sees a fused map: points from the depth of several views along the handheld trajectory,
// world frame, true normals, and the simulated CNN's probabilities at each point's pixel
// (errors spatially correlated, `accuracy` of the argmax right).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "core/class_set.h"

namespace semap::synth {

struct NoisyCloud {
  ClassSet classes;
  std::vector<Eigen::Vector3f> position;
  std::vector<Eigen::Vector3f> normal;
  std::vector<float> probability;  // classes per point, rows sum to 1
  std::vector<uint8_t> truth;
  double median_depth = 0;  // of the views, the map's reference scale
};

// At most `points` points: five or more views rendered at 320 x 240, every stride-th pixel.
NoisyCloud noisyRoomCloud(size_t points, double accuracy, uint32_t seed);

}  // namespace semap::synth
