#include "slam/se3_tracker.h"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "core/image_pyramid.h"
#include "core/lanes.h"

namespace semap::slam {
namespace {

// Pose (6) and brightness gain and offset (2).
constexpr int kParameters = 8;
using Vector8d = Eigen::Matrix<double, kParameters, 1>;
using Matrix8d = Eigen::Matrix<double, kParameters, kParameters>;

float imageVariance(const TrackerOptions& options) {
  return 2.0f * options.pixel_noise * options.pixel_noise;
}

// What one point contributes at a pose: kept by the evaluation so that the normal equations
// are built, from the same values, only for the poses the solver goes on from. More than
// half of the evaluated poses are rejected or end the level (measured on the handheld
// room), and the equations are most of a point's cost.
struct PointTerm {
  Eigen::Vector3f p;      // in the frame's coordinates
  float gx, gy;           // the frame's intensity gradient at the point's projection
  float intensity;        // the keyframe's
  float frame_intensity;  // the frame's at the projection
  float weight;           // Huber weight over the residual's variance
  float residual;
  uint32_t point;  // index in the level's points
};

// The photometric cost of one pose.
struct Evaluation {
  std::vector<PointTerm> terms;  // the points that landed in the frame
  double cost = 0;               // Huber cost, summed, with the brightness prior's
  int inside() const { return static_cast<int>(terms.size()); }
  double meanCost() const { return inside() > 0 ? cost / inside() : INFINITY; }
};

// Of the terms, how many are within the Huber threshold (TrackingResult::quality).
int goodTerms(const Evaluation& evaluation, const std::vector<ReferencePoint>& points,
              const TrackerOptions& options) {
  const float good_base = options.huber * std::sqrt(imageVariance(options));
  int good = 0;
  for (const PointTerm& term : evaluation.terms)
    if (std::abs(term.residual) <=
        good_base + options.good_gradient_factor * points[term.point].gradient)
      ++good;
  return good;
}

// Pearson correlation of keyframe (k) and frame (f) intensities over the terms.
double correlation(const Evaluation& evaluation) {
  if (evaluation.inside() < 2) return 0;
  double sum_k = 0, sum_f = 0, sum_kk = 0, sum_ff = 0, sum_kf = 0;
  for (const PointTerm& term : evaluation.terms) {
    sum_k += term.intensity;
    sum_f += term.frame_intensity;
    sum_kk += double(term.intensity) * term.intensity;
    sum_ff += double(term.frame_intensity) * term.frame_intensity;
    sum_kf += double(term.intensity) * term.frame_intensity;
  }
  const double n = evaluation.inside();
  const double cov = sum_kf - sum_k * sum_f / n;
  const double var_k = sum_kk - sum_k * sum_k / n, var_f = sum_ff - sum_f * sum_f / n;
  return var_k > 0 && var_f > 0 ? cov / std::sqrt(var_k * var_f) : 0;
}

// Gauss-Newton's normal equations of one evaluation.
struct NormalEquations {
  Matrix8d hessian = Matrix8d::Zero();
  Vector8d gradient = Vector8d::Zero();
};

// The upper triangle of hessian += weight j j^T, in the order and rounding of Eigen's
// selfadjointView<Upper>().rankUpdate(j, weight), whose dynamic-size loop took a quarter of
// the tracker's time; with the sizes known here the compiler unrolls it.
inline void addRankOne(Matrix8d& hessian, const Vector8d& j, double weight) {
  for (int c = 0; c < kParameters; ++c) {
    const double factor = weight * j[c];
    for (int r = 0; r <= c; ++r) hessian(r, c) += factor * j[r];
  }
}

// The prior's weight: as many residuals as brightness_prior of the points; 0 when off.
double brightnessPriorWeight(const TrackerOptions& options, int inside) {
  if (!options.affine_brightness || options.brightness_prior <= 0) return 0;
  return options.brightness_prior * inside / imageVariance(options);
}
constexpr double kPriorIntensity = 128;  // a gain change as the residual it makes at mid-grey

// Each point's position in the keyframe: the same for every pose a level evaluates.
void keyframePositions(const std::vector<ReferencePoint>& points, const PinholeCamera& camera,
                       std::vector<Eigen::Vector3f>& out) {
  out.clear();
  out.reserve(points.size());
  const float fx = static_cast<float>(camera.fx), fy = static_cast<float>(camera.fy);
  const float cx = static_cast<float>(camera.cx), cy = static_cast<float>(camera.cy);
  for (const ReferencePoint& point : points) {
    const Eigen::Vector3f ray((point.x - cx) / fx, (point.y - cy) / fy, 1.0f);
    out.push_back(ray / point.idepth);
  }
}

// Fills `out` (its buffer reused) with the cost of the frame at `frame_from_keyframe`; the
// points' keyframe positions are `positions` (keyframePositions). Four points at a time, one
// per lane (core/lanes.h), each lane with the one-point arithmetic; the costs are summed and
// the terms kept in the points' order.
void evaluate(const std::vector<ReferencePoint>& points,
              const std::vector<Eigen::Vector3f>& positions, const PyramidLevel& target,
              const SE3& frame_from_keyframe, float gain, float offset,
              const TrackerOptions& options, Evaluation& out) {
  std::vector<PointTerm> terms = std::move(out.terms);
  terms.clear();
  out = Evaluation{};
  const PinholeCamera& fc = target.camera;
  const Eigen::Matrix3f r = frame_from_keyframe.rotationMatrix().cast<float>();
  const Eigen::Vector3f t = frame_from_keyframe.translation().cast<float>();
  const float fx = static_cast<float>(fc.fx), fy = static_cast<float>(fc.fy);
  const float cx = static_cast<float>(fc.cx), cy = static_cast<float>(fc.cy);
  const float max_x = static_cast<float>(target.image.cols) - 2.001f;
  const float max_y = static_cast<float>(target.image.rows) - 2.001f;
  const float image_variance = imageVariance(options);
  const float huber = options.huber;

  const size_t n = points.size();
  for (size_t first = 0; first < n; first += kLanes) {
    Lanes kx, ky, kz, intensity, idepth, point_variance;
    LaneMask present;  // lanes past the last point repeat it and count for nothing
    for (int k = 0; k < kLanes; ++k) {
      const size_t i = std::min(first + static_cast<size_t>(k), n - 1);
      kx[k] = positions[i].x();
      ky[k] = positions[i].y();
      kz[k] = positions[i].z();
      intensity[k] = points[i].intensity;
      idepth[k] = points[i].idepth;
      point_variance[k] = points[i].variance;
      present[k] = first + static_cast<size_t>(k) < n ? -1 : 0;
    }
    // In the frame, in Eigen's order for rotation * position + translation: a row's first
    // product plus the sum of the other two.
    const Lanes px = r(0, 0) * kx + (r(0, 1) * ky + r(0, 2) * kz) + t.x();
    const Lanes py = r(1, 0) * kx + (r(1, 1) * ky + r(1, 2) * kz) + t.y();
    const Lanes pz = r(2, 0) * kx + (r(2, 1) * ky + r(2, 2) * kz) + t.z();
    const Lanes inverse_z = 1.0f / pz;
    const Lanes u = fx * px * inverse_z + cx, v = fy * py * inverse_z + cy;
    const LaneMask inside = present & (pz > 0) & (u >= 1) & (v >= 1) & (u <= max_x) & (v <= max_y);
    Lanes sample0 = {}, sample1 = {}, sample2 = {};
    bool any = false;
    for (int k = 0; k < kLanes; ++k) {
      if (!inside[k]) continue;
      any = true;
      const cv::Vec3f sample = sampleBilinear3(target.intensity_gradient, u[k], v[k]);
      sample0[k] = sample[0];
      sample1[k] = sample[1];
      sample2[k] = sample[2];
    }
    if (!any) continue;
    const Lanes residual = sample0 - (gain * intensity + offset);
    const Lanes gx = sample1 * fx, gy = sample2 * fy;

    // d residual / d inverse depth, through the translation: pi(R r + t d) moves along t.
    const Lanes du_dd = (t.x() - px * inverse_z * t.z()) * inverse_z;
    const Lanes dv_dd = (t.y() - py * inverse_z * t.z()) * inverse_z;
    const Lanes dr_dd = (gx * du_dd + gy * dv_dd) / idepth;
    const Lanes variance = image_variance + dr_dd * dr_dd * point_variance;
    Lanes root;
    for (int k = 0; k < kLanes; ++k) root[k] = std::sqrt(variance[k]);
    const Lanes normalised = residual / root;
    Lanes magnitude;
    for (int k = 0; k < kLanes; ++k) magnitude[k] = std::abs(normalised[k]);
    const LaneMask quadratic = magnitude <= huber;
    const Lanes cost = quadratic ? normalised * normalised : 2 * huber * magnitude - huber * huber;
    const Lanes weight = quadratic ? 1.0f / variance : huber / magnitude / variance;
    for (int k = 0; k < kLanes; ++k) {
      if (!inside[k]) continue;
      out.cost += cost[k];
      terms.push_back({{px[k], py[k], pz[k]},
                       sample1[k],
                       sample2[k],
                       intensity[k],
                       sample0[k],
                       weight[k],
                       residual[k],
                       static_cast<uint32_t>(first) + static_cast<uint32_t>(k)});
    }
  }
  out.terms = std::move(terms);
  if (const double weight = brightnessPriorWeight(options, out.inside()); weight > 0) {
    const double gain_residual = kPriorIntensity * (gain - 1.0);
    out.cost += weight * (gain_residual * gain_residual + double(offset) * offset);
  }
}

NormalEquations normalEquations(const Evaluation& evaluation, const PinholeCamera& camera,
                                float gain, float offset, const TrackerOptions& options) {
  NormalEquations out;
  const float fx = static_cast<float>(camera.fx), fy = static_cast<float>(camera.fy);
  for (const PointTerm& term : evaluation.terms) {
    Vector8d j;
    j.head<6>() = photometricJacobian(term.p.cast<double>(), term.gx, term.gy, fx, fy);
    j[6] = -term.intensity;
    j[7] = -1.0;
    addRankOne(out.hessian, j, term.weight);
    out.gradient += static_cast<double>(term.weight * term.residual) * j;
  }
  out.hessian = out.hessian.selfadjointView<Eigen::Upper>();
  if (const double weight = brightnessPriorWeight(options, evaluation.inside()); weight > 0) {
    const double gain_residual = kPriorIntensity * (gain - 1.0);
    out.hessian(6, 6) += weight * kPriorIntensity * kPriorIntensity;
    out.hessian(7, 7) += weight;
    out.gradient[6] += weight * kPriorIntensity * gain_residual;
    out.gradient[7] += weight * offset;
  }
  return out;
}

}  // namespace

Vector6d photometricJacobian(const Eigen::Vector3d& p, double gx, double gy, double fx, double fy) {
  const double inverse_z = 1.0 / p.z();
  // d residual / d p for the frame point p (gradient times the projection's Jacobian).
  const Eigen::Vector3d j_point(gx * fx * inverse_z, gy * fy * inverse_z,
                                -(gx * fx * p.x() + gy * fy * p.y()) * inverse_z * inverse_z);
  // exp(x) p ~ p + rho + omega x p: d/d rho = I, d/d omega = -hat(p).
  Vector6d j;
  j.head<3>() = j_point;
  j.tail<3>() = p.cross(j_point);
  return j;
}

int finestTrackingLevel(const TrackerOptions& options, int width) {
  int level = 0;
  while (level < options.coarsest_level && (width >> (level + 1)) >= options.finest_width) ++level;
  return level;
}

TrackingResult trackSE3(const TrackingReference& reference, const Frame& frame,
                        const SE3& initial_frame_from_keyframe, AffineBrightness initial,
                        const TrackerOptions& options) {
  TrackingResult result;
  SE3 pose = initial_frame_from_keyframe;
  float gain = options.affine_brightness ? initial.gain : 1.0f;
  float offset = options.affine_brightness ? initial.offset : 0.0f;
  const int parameters = options.affine_brightness ? kParameters : 6;
  result.valid = true;
  const int finest_level = finestTrackingLevel(options, frame.grey().cols);
  if (finest_level == 0 && !frame.pyramid.hasFinestGradient())
    throw std::logic_error("trackSE3: frame " + std::to_string(frame.index) +
                           " has no finest-level gradients to track at level 0");

  Evaluation current, trial;  // their buffers reused from level to level
  std::vector<Eigen::Vector3f> positions;
  for (int level = options.coarsest_level; level >= finest_level; --level) {
    const auto& points = reference.levels[static_cast<size_t>(level)];
    const PyramidLevel& reference_level = reference.keyframe->pyramid.level(level);
    const PyramidLevel& frame_level = frame.pyramid.level(level);
    keyframePositions(points, reference_level.camera, positions);
    evaluate(points, positions, frame_level, pose, gain, offset, options, current);
    if (current.inside() < options.min_points) {
      // A sparse keyframe can hold too few points at the coarse levels while the finer ones
      // hold plenty: those levels are skipped, and only the finest decides.
      if (level > finest_level) continue;
      result.valid = false;
      break;
    }
    const int max_iterations = options.max_iterations[static_cast<size_t>(level)];
    NormalEquations equations;
    if (max_iterations > 0)
      equations = normalEquations(current, frame_level.camera, gain, offset, options);
    double lambda = options.lambda_initial;
    for (int iteration = 0; iteration < max_iterations; ++iteration) {
      ++result.iterations;
      Matrix8d a = equations.hessian.topLeftCorner(parameters, parameters);
      for (int k = 0; k < parameters; ++k) a(k, k) *= 1.0 + lambda;
      const Eigen::VectorXd step = a.topLeftCorner(parameters, parameters)
                                       .ldlt()
                                       .solve(-equations.gradient.head(parameters));
      if (!step.allFinite()) break;
      Vector6d twist = step.head<6>();
      const SE3 trial_pose = SE3::exp(twist) * pose;
      const float trial_gain =
          parameters == kParameters ? gain + static_cast<float>(step[6]) : gain;
      const float trial_offset =
          parameters == kParameters ? offset + static_cast<float>(step[7]) : offset;
      evaluate(points, positions, frame_level, trial_pose, trial_gain, trial_offset, options,
               trial);
      if (trial.inside() >= options.min_points && trial.meanCost() < current.meanCost()) {
        const bool converged = trial.meanCost() / current.meanCost() > options.converged_ratio;
        pose = trial_pose;
        gain = trial_gain;
        offset = trial_offset;
        std::swap(current, trial);
        lambda = lambda <= 0.2 ? 0.0 : lambda * options.lambda_down;
        if (converged) break;
        if (iteration + 1 < max_iterations)
          equations = normalEquations(current, frame_level.camera, gain, offset, options);
      } else {
        if (step.norm() < options.min_step) break;
        lambda = lambda == 0 ? 1e-3 : lambda * options.lambda_up;
      }
    }
    if (level == finest_level) {
      result.quality = static_cast<float>(goodTerms(current, points, options)) /
                       static_cast<float>(current.inside());
      result.usage = static_cast<float>(current.inside()) / static_cast<float>(points.size());
      result.mean_residual = static_cast<float>(current.meanCost());
      result.points = current.inside();
      result.correlation = static_cast<float>(correlation(current));
    }
  }
  if (!(gain < options.max_gain_change && gain * options.max_gain_change > 1.0f) ||
      !(result.correlation >= options.min_correlation))
    result.valid = false;
  result.frame_from_keyframe = pose;
  result.brightness = {gain, offset};
  return result;
}

}  // namespace semap::slam
