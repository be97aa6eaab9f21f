#include "map/motion_check.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace semap::map {
namespace {

enum class Seen { Nothing, Support, Occluded, LookedThrough };

// What `view` measured around point `c` (view camera frame) of relative inverse-depth
// sigma `point_sigma`.
Seen seenBy(const DepthView& view, const Eigen::Vector3d& c, double point_sigma,
            const MotionCheckOptions& o) {
  if (!(c.z() > 1e-6)) return Seen::Nothing;
  const PinholeCamera& k = view.camera;
  const int u = static_cast<int>(std::floor(k.fx * c.x() / c.z() + k.cx + 0.5));
  const int v = static_cast<int>(std::floor(k.fy * c.y() / c.z() + k.cy + 0.5));
  if (u < 0 || v < 0 || u >= k.width || v >= k.height) return Seen::Nothing;
  bool behind = false, in_front = false;
  for (int y = std::max(0, v - o.radius); y <= std::min(k.height - 1, v + o.radius); ++y)
    for (int x = std::max(0, u - o.radius); x <= std::min(k.width - 1, u + o.radius); ++x) {
      const float d = view.inverse_depth.at<float>(y, x);
      if (!(d > 0)) continue;
      // The measured inverse depth relative to the point's: 1 where they agree.
      const double ratio = c.z() * d;
      const double sigma = std::hypot(c.z() * view.sigma.at<float>(y, x), point_sigma);
      const double difference = ratio - 1.0;
      if (std::abs(difference) <= o.sigmas * sigma) return Seen::Support;
      (difference < 0 ? behind : in_front) = true;
    }
  if (in_front) return Seen::Occluded;
  return behind ? Seen::LookedThrough : Seen::Nothing;
}

}  // namespace

void MotionCheckOptions::validate() const {
  if (radius < 0 || radius > 8)
    throw std::invalid_argument("motion check: radius must be in [0, 8]");
  if (!(sigmas > 0)) throw std::invalid_argument("motion check: sigmas must be positive");
  if (min_violations < 1)
    throw std::invalid_argument("motion check: min_violations must be at least 1");
  if (!(point_relative_sigma > 0 && point_relative_sigma < 1))
    throw std::invalid_argument("motion check: point_relative_sigma must be in (0, 1)");
}

std::vector<MotionVerdict> checkMotion(std::span<const TestedPoint> points,
                                       const Sim3& world_from_keyframe,
                                       std::span<const DepthView> views,
                                       const MotionCheckOptions& o) {
  o.validate();
  std::vector<Sim3> view_from_keyframe;
  for (const DepthView& view : views)
    view_from_keyframe.push_back(view.world_from_camera.inverse() * world_from_keyframe);
  std::vector<MotionVerdict> verdicts(points.size());
  for (size_t i = 0; i < points.size(); ++i) {
    const double sigma =
        points[i].relative_sigma > 0 ? points[i].relative_sigma : o.point_relative_sigma;
    MotionVerdict& verdict = verdicts[i];
    for (size_t k = 0; k < views.size(); ++k) {
      const Seen seen =
          seenBy(views[k], view_from_keyframe[k] * points[i].position.cast<double>(), sigma, o);
      if (seen == Seen::Support) ++verdict.supports;
      if (seen == Seen::LookedThrough) ++verdict.violations;
    }
    verdict.dynamic = verdict.supports == 0 && verdict.violations >= o.min_violations;
  }
  return verdicts;
}

}  // namespace semap::map
