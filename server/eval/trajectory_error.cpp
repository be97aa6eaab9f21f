#include "eval/trajectory_error.h"

#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>
#include <numbers>
#include <stdexcept>

namespace semap::eval {

Alignment alignmentFromName(const std::string& name) {
  if (name == "none") return Alignment::None;
  if (name == "se3") return Alignment::SE3;
  if (name == "sim3") return Alignment::Sim3;
  throw std::invalid_argument("unknown alignment '" + name + "' (known: none, se3, sim3)");
}

const char* alignmentName(Alignment alignment) {
  switch (alignment) {
    case Alignment::None:
      return "none";
    case Alignment::SE3:
      return "se3";
    case Alignment::Sim3:
      return "sim3";
  }
  return "?";
}

Sim3 umeyamaAlignment(const std::vector<Eigen::Vector3d>& from,
                      const std::vector<Eigen::Vector3d>& to, bool with_scale) {
  if (from.size() != to.size()) throw std::invalid_argument("alignment: point counts differ");
  if (from.size() < 2) throw std::invalid_argument("alignment: needs at least 2 points");
  const double n = static_cast<double>(from.size());
  Eigen::Vector3d mean_from = Eigen::Vector3d::Zero(), mean_to = Eigen::Vector3d::Zero();
  for (size_t i = 0; i < from.size(); ++i) mean_from += from[i], mean_to += to[i];
  mean_from /= n;
  mean_to /= n;
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
  double variance_from = 0;
  for (size_t i = 0; i < from.size(); ++i) {
    covariance += (to[i] - mean_to) * (from[i] - mean_from).transpose();
    variance_from += (from[i] - mean_from).squaredNorm();
  }
  covariance /= n;
  variance_from /= n;
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(covariance,
                                              Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d s = Eigen::Matrix3d::Identity();
  if (svd.matrixU().determinant() * svd.matrixV().determinant() < 0) s(2, 2) = -1;  // no reflection
  const Eigen::Matrix3d rotation = svd.matrixU() * s * svd.matrixV().transpose();
  const double scale = with_scale && variance_from > 0
                           ? (svd.singularValues().asDiagonal() * s).trace() / variance_from
                           : 1.0;
  const Eigen::Vector3d translation = mean_to - scale * rotation * mean_from;
  return Sim3(Eigen::Quaterniond(rotation), translation, scale);
}

std::vector<std::pair<size_t, size_t>> associate(const std::vector<TimedPose>& estimate,
                                                 const std::vector<TimedPose>& ground_truth,
                                                 double max_dt_s) {
  struct Candidate {
    double dt;
    size_t e, g;
  };
  std::vector<Candidate> candidates;
  for (size_t e = 0; e < estimate.size(); ++e) {
    // Ground truth is sorted by time: look only at the window around the estimate's time.
    const double t = estimate[e].t_s;
    auto it = std::lower_bound(ground_truth.begin(), ground_truth.end(), t - max_dt_s,
                               [](const TimedPose& p, double value) { return p.t_s < value; });
    for (; it != ground_truth.end() && it->t_s <= t + max_dt_s; ++it)
      candidates.push_back(
          {std::abs(it->t_s - t), e, static_cast<size_t>(it - ground_truth.begin())});
  }
  std::sort(candidates.begin(), candidates.end(), [](const Candidate& a, const Candidate& b) {
    return a.dt != b.dt ? a.dt < b.dt : a.e != b.e ? a.e < b.e : a.g < b.g;
  });
  std::vector<bool> used_e(estimate.size()), used_g(ground_truth.size());
  std::vector<std::pair<size_t, size_t>> pairs;
  for (const Candidate& c : candidates) {
    if (used_e[c.e] || used_g[c.g]) continue;
    used_e[c.e] = used_g[c.g] = true;
    pairs.emplace_back(c.e, c.g);
  }
  std::sort(pairs.begin(), pairs.end());
  return pairs;
}

TrajectoryError evaluateTrajectory(const std::vector<TimedPose>& estimate,
                                   const std::vector<TimedPose>& ground_truth,
                                   const TrajectoryErrorOptions& options) {
  const auto pairs = associate(estimate, ground_truth, options.max_dt_s);
  if (pairs.size() < 3)
    throw std::invalid_argument("trajectory error: only " + std::to_string(pairs.size()) +
                                " poses could be associated within " +
                                std::to_string(options.max_dt_s) + " s (need 3)");
  if (options.rpe_delta < 1)
    throw std::invalid_argument("trajectory error: rpe_delta must be >= 1");
  std::vector<Eigen::Vector3d> from, to;
  for (const auto& [e, g] : pairs) {
    from.push_back(estimate[e].world_from_camera.translation());
    to.push_back(ground_truth[g].world_from_camera.translation());
  }
  TrajectoryError result;
  result.pairs = pairs.size();
  result.alignment = options.alignment;
  if (options.alignment != Alignment::None)
    result.gt_from_estimate = umeyamaAlignment(from, to, options.alignment == Alignment::Sim3);

  std::vector<double> errors;
  double squared = 0;
  for (size_t i = 0; i < pairs.size(); ++i) {
    const double error = (result.gt_from_estimate * from[i] - to[i]).norm();
    errors.push_back(error);
    squared += error * error;
    if (i > 0) result.ground_truth_length_m += (to[i] - to[i - 1]).norm();
  }
  result.ate_rmse_m = std::sqrt(squared / errors.size());
  double sum = 0;
  for (double e : errors) sum += e;
  result.ate_mean_m = sum / errors.size();
  result.ate_max_m = *std::max_element(errors.begin(), errors.end());
  std::vector<double> sorted = errors;
  std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2, sorted.end());
  result.ate_median_m = sorted[sorted.size() / 2];

  // RPE on the aligned estimate: the motion between poses i and i + delta, compared.
  const double scale = result.gt_from_estimate.scale();
  auto scaled = [&](const SE3& pose) { return SE3(pose.rotation(), scale * pose.translation()); };
  double rpe_squared = 0, rpe_rotation = 0;
  size_t rpe_count = 0;
  for (size_t i = 0; i + options.rpe_delta < pairs.size(); ++i) {
    const size_t j = i + options.rpe_delta;
    const SE3 gt_motion = ground_truth[pairs[i].second].world_from_camera.inverse() *
                          ground_truth[pairs[j].second].world_from_camera;
    const SE3 est_motion = scaled(estimate[pairs[i].first].world_from_camera).inverse() *
                           scaled(estimate[pairs[j].first].world_from_camera);
    const SE3 error = gt_motion.inverse() * est_motion;
    rpe_squared += error.translation().squaredNorm();
    rpe_rotation += rotationAngle(error.rotation());
    ++rpe_count;
  }
  if (rpe_count > 0) {
    result.rpe_translation_rmse_m = std::sqrt(rpe_squared / rpe_count);
    result.rpe_rotation_mean_deg = rpe_rotation / rpe_count * 180.0 / std::numbers::pi;
  }
  return result;
}

nlohmann::json TrajectoryError::toJson() const {
  const Eigen::Quaterniond& q = gt_from_estimate.rotation();
  const Eigen::Vector3d& t = gt_from_estimate.translation();
  return {{"pairs", pairs},
          {"ate_rmse_m", ate_rmse_m},
          {"ate_mean_m", ate_mean_m},
          {"ate_median_m", ate_median_m},
          {"ate_max_m", ate_max_m},
          {"rpe_translation_rmse_m", rpe_translation_rmse_m},
          {"rpe_rotation_mean_deg", rpe_rotation_mean_deg},
          {"ground_truth_length_m", ground_truth_length_m},
          {"ate_rmse_fraction_of_length",
           ground_truth_length_m > 0 ? ate_rmse_m / ground_truth_length_m : 0.0},
          {"alignment",
           {{"method", alignmentName(alignment)},
            {"scale", gt_from_estimate.scale()},
            {"translation", {t.x(), t.y(), t.z()}},
            {"quaternion_xyzw", {q.x(), q.y(), q.z(), q.w()}}}}};
}

}  // namespace semap::eval
