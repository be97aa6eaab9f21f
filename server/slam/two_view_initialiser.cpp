#include "slam/two_view_initialiser.h"

#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <numbers>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>
#include <optional>

#include "core/median.h"
#include "slam/optical_flow.h"
#include "slam/track_bundle_adjustment.h"
#include "slam/two_view_geometry.h"

namespace semap::slam {
namespace {

cv::Mat greyBytes(const Frame& frame) {
  cv::Mat grey;
  frame.grey().convertTo(grey, CV_8U);
  return grey;
}

Eigen::Vector3d bearing(const PinholeCamera& c, const cv::Point2f& p) {
  return Eigen::Vector3d((p.x - c.cx) / c.fx, (p.y - c.cy) / c.fy, 1.0).normalized();
}

// Every frame's positions of the tracks in `alive` only, in that order.
void keepTracks(const std::vector<size_t>& alive,
                std::vector<std::vector<cv::Point2f>>* positions) {
  for (auto& row : *positions) {
    std::vector<cv::Point2f> kept;
    kept.reserve(alive.size());
    for (size_t i : alive) kept.push_back(row[i]);
    row.swap(kept);
  }
}

// recoverPose()'s rotation and translation, the translation scaled to unit length.
SE3 unitPose(const cv::Mat& r, const cv::Mat& t) {
  const SE3 pose = poseFromCv(r, t);
  return SE3(pose.rotation(), pose.translation().normalized());
}

// A track's point in the reference frame by linear triangulation (DLT on normalised
// coordinates), or nullopt when it lies behind either camera, reprojects farther than
// `max_reprojection_px` from `seen`, or is seen under too small an angle.
std::optional<Eigen::Vector3d> triangulate(const Eigen::Vector3d& from, const Eigen::Vector3d& to,
                                           const Eigen::Vector2d& seen,
                                           const SE3& current_from_reference,
                                           const PinholeCamera& camera, double max_reprojection_px,
                                           double min_cos_angle) {
  const std::optional<Eigen::Vector3d> found = linearTriangulation(
      (from / from.z()).head<2>(), SE3(), (to / to.z()).head<2>(), current_from_reference);
  if (!found) return std::nullopt;
  const Eigen::Vector3d& point = *found;
  const Eigen::Vector3d in_current = current_from_reference * point;
  if (point.z() <= 0 || in_current.z() <= 0) return std::nullopt;
  if ((camera.project(in_current) - seen).norm() > max_reprojection_px) return std::nullopt;
  const Eigen::Vector3d centre_ray = point - current_from_reference.inverse().translation();
  if (point.normalized().dot(centre_ray.normalized()) > min_cos_angle) return std::nullopt;
  return point;
}

}  // namespace

const char* statusName(InitialiserStatus status) {
  switch (status) {
    case InitialiserStatus::kNeedMore:
      return "need_more";
    case InitialiserStatus::kWaitingForTranslation:
      return "waiting_for_translation";
    case InitialiserStatus::kReferenceReset:
      return "reference_reset";
    case InitialiserStatus::kFailed:
      return "failed";
    case InitialiserStatus::kSucceeded:
      return "succeeded";
  }
  return "unknown";
}

double rotationCompensatedParallax(const std::vector<Eigen::Vector3d>& from,
                                   const std::vector<Eigen::Vector3d>& to) {
  if (from.size() < 3 || from.size() != to.size()) return 0;
  auto fit = [&](const std::vector<size_t>& use) {
    Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
    for (size_t i : use) covariance += to[i] * from[i].transpose();
    Eigen::JacobiSVD<Eigen::Matrix3d> svd(covariance, Eigen::ComputeFullU | Eigen::ComputeFullV);
    Eigen::Matrix3d d = Eigen::Matrix3d::Identity();
    if ((svd.matrixU() * svd.matrixV().transpose()).determinant() < 0) d(2, 2) = -1;
    return Eigen::Matrix3d(svd.matrixU() * d * svd.matrixV().transpose());
  };
  std::vector<size_t> all(from.size());
  for (size_t i = 0; i < all.size(); ++i) all[i] = i;
  auto angles = [&](const Eigen::Matrix3d& r) {
    std::vector<double> a(from.size());
    // atan2 of sine and cosine: acos loses small angles to rounding (acos(1 - 1e-16) = 1e-8).
    for (size_t i = 0; i < from.size(); ++i) {
      const Eigen::Vector3d rotated = r * from[i];
      a[i] = std::atan2(rotated.cross(to[i]).norm(), rotated.dot(to[i]));
    }
    return a;
  };
  // Refit on the better half so that mismatches do not bend the rotation.
  Eigen::Matrix3d rotation = fit(all);
  std::vector<double> a = angles(rotation);
  const double threshold = 3.0 * median(a);
  std::vector<size_t> inliers;
  for (size_t i = 0; i < a.size(); ++i)
    if (a[i] <= threshold) inliers.push_back(i);
  if (inliers.size() >= 3) rotation = fit(inliers);
  return median(angles(rotation));
}

TwoViewInitialiser::TwoViewInitialiser(const InitialiserOptions& options) : options_(options) {}

void TwoViewInitialiser::reset() {
  reference_.reset();
  frames_.clear();
  positions_.clear();
  parallax_px_.clear();
  previous_grey_.release();
}

void TwoViewInitialiser::setReference(const FramePtr& frame, const cv::Mat& grey) {
  reference_ = frame;
  std::vector<cv::Point2f> corners;
  cv::goodFeaturesToTrack(grey, corners, options_.features, options_.corner_quality,
                          options_.min_corner_distance);
  frames_ = {frame};
  parallax_px_ = {0.0f};
  positions_ = {corners};
  previous_grey_ = grey;
}

InitialiserStatus TwoViewInitialiser::addFrame(const FramePtr& frame, TwoViewResult* result) {
  const cv::Mat grey = greyBytes(*frame);
  if (!reference_ || static_cast<int>(positions_.front().size()) < options_.min_matches) {
    setReference(frame, grey);
    return InitialiserStatus::kNeedMore;
  }
  // Follow every track into this frame, and back again to check it.
  std::vector<cv::Point2f> next;
  const std::vector<size_t> alive = followedBothWays(previous_grey_, grey, positions_.back(), &next,
                                                     options_.max_forward_backward_px);
  frames_.push_back(frame);
  positions_.push_back(next);
  keepTracks(alive, &positions_);
  previous_grey_ = grey;
  if (static_cast<int>(alive.size()) < options_.min_matches) {
    setReference(frame, grey);
    return InitialiserStatus::kReferenceReset;
  }
  const std::vector<cv::Point2f>& from_px = positions_.front();
  const std::vector<cv::Point2f>& to_px = positions_.back();

  const PinholeCamera& camera = frame->camera();
  std::vector<Eigen::Vector3d> from, to;
  for (size_t i = 0; i < from_px.size(); ++i) {
    from.push_back(bearing(camera, from_px[i]));
    to.push_back(bearing(camera, to_px[i]));
  }
  last_parallax_px_ = static_cast<float>(rotationCompensatedParallax(from, to) * camera.fx);
  parallax_px_.push_back(last_parallax_px_);
  // Survival counts from the tracks followed into the first frame: corners too weak to
  // follow at all say nothing about the view leaving.
  if (frames_.size() == 2) first_tracks_ = alive.size();
  const bool view_leaving = static_cast<float>(alive.size()) <
                            options_.min_track_survival * static_cast<float>(first_tracks_);
  const float min_parallax_px = options_.min_parallax * static_cast<float>(camera.width);
  const float needed_px =
      view_leaving ? min_parallax_px : options_.good_parallax * static_cast<float>(camera.width);
  if (last_parallax_px_ < needed_px) return InitialiserStatus::kWaitingForTranslation;

  const cv::Matx33d k(camera.fx, 0, camera.cx, 0, camera.fy, camera.cy, 0, 0, 1);
  cv::Mat inlier_mask;
  const cv::Mat essential = cv::findEssentialMat(from_px, to_px, k, cv::RANSAC, 0.999,
                                                 options_.ransac_threshold_px, inlier_mask);
  if (essential.rows != 3 || essential.cols != 3) return InitialiserStatus::kFailed;
  cv::Mat r, t;
  const int inliers = cv::recoverPose(essential, from_px, to_px, k, r, t, inlier_mask);
  if (inliers < options_.min_points) return InitialiserStatus::kFailed;

  const SE3 current_from_reference = unitPose(r, t);

  // Every inlier triangulated.
  const double min_cos_angle = std::cos(options_.min_angle_deg * std::numbers::pi / 180.0);
  TwoViewResult out;
  std::vector<size_t> used;     // tracks triangulated
  std::vector<double> idepths;  // their inverse depths in the reference
  for (size_t i = 0; i < from_px.size(); ++i) {
    if (!inlier_mask.at<uchar>(static_cast<int>(i))) continue;
    const std::optional<Eigen::Vector3d> point =
        triangulate(from[i], to[i], Eigen::Vector2d(to_px[i].x, to_px[i].y), current_from_reference,
                    camera, options_.max_reprojection_px, min_cos_angle);
    if (!point) continue;
    used.push_back(i);
    idepths.push_back(1.0 / point->z());
  }
  if (static_cast<int>(used.size()) < options_.min_points) return InitialiserStatus::kFailed;

  // Refine every frame's pose and the depths over all tracks seen since the reference.
  std::vector<std::vector<Eigen::Vector2d>> observations(positions_.size());
  for (size_t f = 0; f < positions_.size(); ++f)
    for (size_t i : used) observations[f].emplace_back(positions_[f][i].x, positions_[f][i].y);
  std::vector<SE3> poses;
  const TrackBundleResult bundle =
      adjustTrackBundle(camera, observations, current_from_reference, idepths,
                        options_.max_reprojection_px, options_.bundle_iterations, &poses);
  if (bundle.inliers < options_.min_points) return InitialiserStatus::kFailed;
  // Scale: the current frame one unit from the reference.
  const double unit = poses.back().translation().norm();
  if (!(unit > 0)) return InitialiserStatus::kFailed;
  for (size_t j = 0; j < used.size(); ++j) {
    if (!bundle.inlier[j]) continue;
    out.pixels.emplace_back(from_px[used[j]].x, from_px[used[j]].y);
    out.idepths.push_back(static_cast<float>(idepths[j] * unit));
  }
  for (size_t f = 0; f < frames_.size(); ++f) {
    out.frames_from_reference.emplace_back(frames_[f],
                                           SE3(poses[f].rotation(), poses[f].translation() / unit));
    out.stereo.push_back(f > 0 && parallax_px_[f] >= min_parallax_px);
  }
  out.reference = reference_;
  out.current = frame;
  out.current_from_reference = out.frames_from_reference.back().second;
  out.parallax_px = last_parallax_px_;
  out.inliers = inliers;
  out.reprojection_rms_px = bundle.rms_px;
  *result = std::move(out);
  return InitialiserStatus::kSucceeded;
}

}  // namespace semap::slam
