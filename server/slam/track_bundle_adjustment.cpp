#include "slam/track_bundle_adjustment.h"

#include <ceres/ceres.h>
#include <ceres/rotation.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <opencv2/calib3d.hpp>

namespace semap::slam {
namespace {

// Reprojection of a reference bearing b with inverse depth rho into a frame with pose
// (angle-axis, translation): pi(R b + t rho), which stays finite at rho = 0 (infinity).
struct ReprojectionCost {
  ReprojectionCost(const Eigen::Vector3d& bearing, const Eigen::Vector2d& seen,
                   const PinholeCamera& camera)
      : b(bearing), uv(seen), fx(camera.fx), fy(camera.fy), cx(camera.cx), cy(camera.cy) {}

  template <typename T>
  bool operator()(const T* pose, const T* idepth, T* residual) const {
    const T bearing[3] = {T(b.x()), T(b.y()), T(b.z())};
    T q[3];
    ceres::AngleAxisRotatePoint(pose, bearing, q);
    for (int k = 0; k < 3; ++k) q[k] += pose[3 + k] * idepth[0];
    if (q[2] <= T(1e-9)) q[2] = T(1e-9);
    residual[0] = T(fx) * q[0] / q[2] + T(cx) - T(uv.x());
    residual[1] = T(fy) * q[1] / q[2] + T(cy) - T(uv.y());
    return true;
  }

  Eigen::Vector3d b;
  Eigen::Vector2d uv;
  double fx, fy, cx, cy;
};

std::array<double, 6> toParameters(const SE3& pose) {
  const Eigen::AngleAxisd aa(pose.rotation());
  const Eigen::Vector3d r = aa.angle() * aa.axis();
  return {
      r.x(), r.y(), r.z(), pose.translation().x(), pose.translation().y(), pose.translation().z()};
}

SE3 fromParameters(const std::array<double, 6>& p) {
  const Eigen::Vector3d r(p[0], p[1], p[2]);
  return SE3(expRotation(r), Eigen::Vector3d(p[3], p[4], p[5]));
}

}  // namespace

TrackBundleResult adjustTrackBundle(const PinholeCamera& camera,
                                    const std::vector<std::vector<Eigen::Vector2d>>& observations,
                                    const SE3& last_from_reference, std::vector<double>& idepths,
                                    double max_reprojection_px, int iterations,
                                    std::vector<SE3>* poses) {
  const size_t frames = observations.size(), tracks = idepths.size();
  std::vector<Eigen::Vector3d> bearings;
  for (const Eigen::Vector2d& p : observations.front())
    bearings.push_back(camera.unproject(p.x(), p.y(), 1.0));

  // Start: PnP for each in-between frame on the triangulated points, chained from the last.
  std::vector<cv::Point3f> points;
  for (size_t k = 0; k < tracks; ++k) {
    const Eigen::Vector3d p = bearings[k] / std::max(idepths[k], 1e-6);
    points.emplace_back(static_cast<float>(p.x()), static_cast<float>(p.y()),
                        static_cast<float>(p.z()));
  }
  const cv::Matx33d k_matrix(camera.fx, 0, camera.cx, 0, camera.fy, camera.cy, 0, 0, 1);
  std::vector<std::array<double, 6>> parameters(frames);
  parameters[0] = toParameters(SE3());
  parameters[frames - 1] = toParameters(last_from_reference);
  for (size_t f = 1; f + 1 < frames; ++f) {
    std::vector<cv::Point2f> seen;
    for (const Eigen::Vector2d& p : observations[f])
      seen.emplace_back(static_cast<float>(p.x()), static_cast<float>(p.y()));
    // Linear interpolation of the two-view motion as the PnP start.
    const double a = static_cast<double>(f) / static_cast<double>(frames - 1);
    std::array<double, 6> start = parameters[frames - 1];
    for (double& v : start) v *= a;
    cv::Mat rvec = (cv::Mat_<double>(3, 1) << start[0], start[1], start[2]);
    cv::Mat tvec = (cv::Mat_<double>(3, 1) << start[3], start[4], start[5]);
    cv::solvePnP(points, seen, k_matrix, cv::noArray(), rvec, tvec, true, cv::SOLVEPNP_ITERATIVE);
    parameters[f] = {rvec.at<double>(0), rvec.at<double>(1), rvec.at<double>(2),
                     tvec.at<double>(0), tvec.at<double>(1), tvec.at<double>(2)};
  }

  ceres::Problem problem;
  // Huber at 1 px: tracks are sub-pixel; beyond that a residual is more likely a bad track.
  constexpr double kHuberPx = 1.0;
  for (size_t f = 1; f < frames; ++f)
    for (size_t k = 0; k < tracks; ++k)
      problem.AddResidualBlock(new ceres::AutoDiffCostFunction<ReprojectionCost, 2, 6, 1>(
                                   new ReprojectionCost(bearings[k], observations[f][k], camera)),
                               new ceres::HuberLoss(kHuberPx), parameters[f].data(), &idepths[k]);
  // The gauge: the median-depth track keeps its inverse depth (fixes the scale).
  std::vector<size_t> order(tracks);
  for (size_t k = 0; k < tracks; ++k) order[k] = k;
  std::nth_element(order.begin(), order.begin() + static_cast<std::ptrdiff_t>(tracks / 2),
                   order.end(), [&](size_t a, size_t b) { return idepths[a] < idepths[b]; });
  problem.SetParameterBlockConstant(&idepths[order[tracks / 2]]);
  ceres::Solver::Options options;
  options.linear_solver_type = ceres::DENSE_SCHUR;
  options.max_num_iterations = iterations;
  options.num_threads = 1;  // deterministic
  options.logging_type = ceres::SILENT;
  ceres::Solver::Summary summary;
  ceres::Solve(options, &problem, &summary);

  poses->clear();
  for (size_t f = 0; f < frames; ++f) poses->push_back(fromParameters(parameters[f]));
  TrackBundleResult result;
  result.inlier.assign(tracks, true);
  double sum2 = 0;
  int count = 0;
  for (size_t k = 0; k < tracks; ++k) {
    if (!(idepths[k] > 0)) {
      result.inlier[k] = false;
      continue;
    }
    double track_sum2 = 0;
    for (size_t f = 1; f < frames && result.inlier[k]; ++f) {
      const Eigen::Vector3d p = (*poses)[f] * (bearings[k] / idepths[k]);
      if (p.z() <= 0) {
        result.inlier[k] = false;
        break;
      }
      const double e = (camera.project(p) - observations[f][k]).norm();
      if (e > max_reprojection_px) result.inlier[k] = false;
      track_sum2 += e * e;
    }
    if (!result.inlier[k]) continue;
    ++result.inliers;
    sum2 += track_sum2;
    count += static_cast<int>(frames - 1);
  }
  result.rms_px = count > 0 ? std::sqrt(sum2 / count) : 0;
  return result;
}

}  // namespace semap::slam
