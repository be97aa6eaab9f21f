#include "eval/keyframe_depth.h"

#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>

namespace semap::eval {

nlohmann::json DepthEvaluation::toJson() const {
  nlohmann::json rows = nlohmann::json::array();
  for (const KeyframeDepthError& k : keyframes)
    rows.push_back({{"id", k.id},
                    {"timestamp", k.t_s},
                    {"points", k.points},
                    {"compared", k.compared},
                    {"scale", k.scale},
                    {"within_2_percent", k.within_2_percent},
                    {"within_5_percent", k.within_5_percent}});
  return {{"keyframes", rows},
          {"scale_drift", scale_drift},
          {"scale_spread", scale_spread},
          {"within_5_percent", within_5_percent}};
}

DepthEvaluation evaluateKeyframeDepth(const std::vector<KeyframeDepthInput>& keyframes,
                                      const PinholeCamera& camera) {
  DepthEvaluation out;
  double first_scale = 0, last_scale = 0, smallest = INFINITY, largest = 0;
  size_t all_compared = 0, all_within = 0;
  for (const KeyframeDepthInput& k : keyframes) {
    const cv::Mat& truth = k.true_depth;
    if (truth.type() != CV_32F || truth.cols != camera.width || truth.rows != camera.height)
      throw std::invalid_argument(
          "keyframe " + std::to_string(k.id) + ": the true depth image is not a " +
          std::to_string(camera.width) + "x" + std::to_string(camera.height) + " float image");
    const SE3 keyframe_from_world = k.world_from_keyframe.inverse();
    std::vector<double> ratios;
    ratios.reserve(k.points.size());
    for (const Eigen::Vector3d& world : k.points) {
      const Eigen::Vector3d p = keyframe_from_world * world;
      if (!(p.z() > 0)) continue;
      const Eigen::Vector2d uv = camera.project(p);
      const long u = std::lround(uv.x()), v = std::lround(uv.y());
      if (u < 0 || v < 0 || u >= camera.width || v >= camera.height) continue;
      const float z = truth.at<float>(static_cast<int>(v), static_cast<int>(u));
      if (z > 0) ratios.push_back(z / p.z());
    }
    KeyframeDepthError e{k.id, k.t_s, static_cast<int>(k.points.size()),
                         static_cast<int>(ratios.size())};
    if (!ratios.empty()) {
      std::vector<double> sorted = ratios;
      std::nth_element(sorted.begin(), sorted.begin() + static_cast<long>(sorted.size() / 2),
                       sorted.end());
      e.scale = sorted[sorted.size() / 2];
      int within_2 = 0, within_5 = 0;
      for (const double r : ratios) {
        const double error = std::abs(r / e.scale - 1);
        within_2 += error <= 0.02 ? 1 : 0;
        within_5 += error <= 0.05 ? 1 : 0;
      }
      e.within_2_percent = static_cast<double>(within_2) / static_cast<double>(ratios.size());
      e.within_5_percent = static_cast<double>(within_5) / static_cast<double>(ratios.size());
      all_compared += ratios.size();
      all_within += static_cast<size_t>(within_5);
      if (first_scale == 0) first_scale = e.scale;
      last_scale = e.scale;
      smallest = std::min(smallest, e.scale);
      largest = std::max(largest, e.scale);
    }
    out.keyframes.push_back(e);
  }
  if (first_scale > 0) {
    out.scale_drift = last_scale / first_scale;
    out.scale_spread = largest / smallest;
    out.within_5_percent = static_cast<double>(all_within) / static_cast<double>(all_compared);
  }
  return out;
}

}  // namespace semap::eval
