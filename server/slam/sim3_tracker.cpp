#include "slam/sim3_tracker.h"

#include <Eigen/Cholesky>
#include <cmath>

#include "core/image_pyramid.h"

namespace semap::slam {
namespace {

struct Normal {
  Matrix7d hessian = Matrix7d::Zero();
  Vector7d gradient = Vector7d::Zero();
  double cost = 0;
  int inside = 0, good = 0, with_depth = 0, good_depth = 0;
  double meanCost() const { return inside > 0 ? cost / inside : INFINITY; }
};

// Adds one Huber-weighted residual with its Jacobian; returns whether it was "good".
bool accumulate(Normal& n, double residual, double variance, const Vector7d& j, double huber) {
  const double e = residual / std::sqrt(variance);
  const double magnitude = std::abs(e);
  double weight;
  bool good = magnitude <= huber;
  if (good) {
    n.cost += e * e;
    weight = 1.0 / variance;
  } else {
    n.cost += 2 * huber * magnitude - huber * huber;
    weight = huber / magnitude / variance;
  }
  n.hessian.selfadjointView<Eigen::Upper>().rankUpdate(j, weight);
  n.gradient += weight * residual * j;
  return good;
}

// `depth_b`: b.denseLevel(level).
Normal linearise(const TrackingReference& a, const TrackingReference& b, const cv::Mat& depth_b,
                 int level, const Sim3& b_from_a, const Sim3TrackerOptions& options) {
  Normal n;
  const auto& points = a.levels[static_cast<size_t>(level)];
  const PinholeCamera& ca = a.keyframe->pyramid.level(level).camera;
  const PyramidLevel& target = b.keyframe->pyramid.level(level);
  const PinholeCamera& cb = target.camera;
  const Eigen::Matrix3d sr = b_from_a.scale() * b_from_a.rotation().toRotationMatrix();
  const Eigen::Vector3d t = b_from_a.translation();
  const double max_x = target.image.cols - 2.001, max_y = target.image.rows - 2.001;
  const double image_variance = 2.0 * options.pixel_noise * options.pixel_noise;

  for (const ReferencePoint& point : points) {
    const Eigen::Vector3d ray((point.x - ca.cx) / ca.fx, (point.y - ca.cy) / ca.fy, 1.0);
    const Eigen::Vector3d p = sr * (ray / point.idepth) + t;
    if (p.z() <= 0) continue;
    const double iz = 1.0 / p.z();
    const double u = cb.fx * p.x() * iz + cb.cx, v = cb.fy * p.y() * iz + cb.cy;
    if (!(u >= 1 && v >= 1 && u <= max_x && v <= max_y)) continue;
    ++n.inside;
    const cv::Vec3f s =
        sampleBilinear3(target.intensity_gradient, static_cast<float>(u), static_cast<float>(v));
    // Photometric residual; d p / d (rho, omega, sigma) = (I, -hat(p), p).
    const Eigen::Vector3d jp(s[1] * cb.fx * iz, s[2] * cb.fy * iz,
                             -(s[1] * cb.fx * p.x() + s[2] * cb.fy * p.y()) * iz * iz);
    Vector7d j;
    j.head<3>() = jp;
    j.segment<3>(3) = p.cross(jp);
    j[6] = jp.dot(p);
    // Inverse-depth uncertainty seen through the translation (as the SE3 tracker).
    const Eigen::Vector3d tz = t * point.idepth;
    const double du = (tz.x() - p.x() * iz * tz.z()) * iz * cb.fx;
    const double dv = (tz.y() - p.y() * iz * tz.z()) * iz * cb.fy;
    const double dr_dd = (s[1] * du + s[2] * dv) / point.idepth;
    if (accumulate(n, s[0] - point.intensity, image_variance + dr_dd * dr_dd * point.variance, j,
                   options.huber))
      ++n.good;

    // Depth residual against B's own map at the nearest pixel.
    const cv::Vec2f db =
        depth_b.at<cv::Vec2f>(static_cast<int>(v + 0.5), static_cast<int>(u + 0.5));
    if (db[0] <= 0) continue;
    ++n.with_depth;
    const double predicted = iz;  // 1 / z of the moved point
    const Eigen::Vector3d jd(0, 0, -iz * iz);
    Vector7d k;
    k.head<3>() = jd;
    k.segment<3>(3) = p.cross(jd);
    k[6] = jd.dot(p);
    // A's variance moves with the depth change (d' / d)^4, as in propagation.
    const double ratio = iz / (point.idepth / b_from_a.scale());
    const double variance =
        point.variance * ratio * ratio * ratio * ratio / (b_from_a.scale() * b_from_a.scale()) +
        db[1];
    if (accumulate(n, predicted - db[0], variance, k, options.huber)) ++n.good_depth;
  }
  n.hessian = n.hessian.selfadjointView<Eigen::Upper>();
  return n;
}

}  // namespace

Sim3Result trackSim3(const TrackingReference& a, const TrackingReference& b,
                     const Sim3& initial_b_from_a, const Sim3TrackerOptions& options) {
  Sim3Result result;
  Sim3 pose = initial_b_from_a;
  result.valid = true;
  for (int level = options.coarsest_level; level >= options.finest_level; --level) {
    const cv::Mat depth_b = b.denseLevel(level);
    Normal current = linearise(a, b, depth_b, level, pose, options);
    if (current.inside < options.min_points) {
      result.valid = false;
      break;
    }
    double lambda = 0;
    for (int iteration = 0; iteration < options.max_iterations[static_cast<size_t>(level)];
         ++iteration) {
      Matrix7d h = current.hessian;
      for (int k = 0; k < 7; ++k) h(k, k) *= 1.0 + lambda;
      const Vector7d step = h.ldlt().solve(-current.gradient);
      if (!step.allFinite()) break;
      const Sim3 trial_pose = Sim3::exp(step) * pose;
      Normal trial = linearise(a, b, depth_b, level, trial_pose, options);
      if (trial.inside >= options.min_points && trial.meanCost() < current.meanCost()) {
        const bool converged = trial.meanCost() / current.meanCost() > 0.999;
        pose = trial_pose;
        current = std::move(trial);
        lambda = lambda <= 0.2 ? 0.0 : lambda * 0.5;
        if (converged) break;
      } else {
        if (step.norm() < 1e-7) break;
        lambda = lambda == 0 ? 1e-3 : lambda * 5;
      }
    }
    if (level == options.finest_level) {
      result.photometric_quality =
          static_cast<float>(current.good) / static_cast<float>(current.inside);
      result.depth_points = current.with_depth;
      result.depth_quality = current.with_depth > 0 ? static_cast<float>(current.good_depth) /
                                                          static_cast<float>(current.with_depth)
                                                    : 0.0f;
      result.hessian = current.hessian;
    }
  }
  result.b_from_a = pose;
  return result;
}

}  // namespace semap::slam
