#include "slam/feature_alignment.h"

#include <algorithm>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>
#include <opencv2/features2d.hpp>

namespace semap::slam {
namespace {

struct Features {
  std::vector<cv::KeyPoint> keypoints;
  cv::Mat descriptors;
};

Features detect(const Frame& frame, int count) {
  cv::Mat grey;
  frame.grey().convertTo(grey, CV_8U);
  Features f;
  cv::ORB::create(count)->detectAndCompute(grey, cv::noArray(), f.keypoints, f.descriptors);
  return f;
}

// The inverse depth of smallest variance within `radius` of `p` at level 0 (0 if none).
float idepthNear(const TrackingReference& reference, const cv::Point2f& p, int radius) {
  const cv::Mat& map = reference.idepth[0];
  const int cx = static_cast<int>(p.x + 0.5f), cy = static_cast<int>(p.y + 0.5f);
  float best = 0, best_variance = INFINITY;
  for (int y = std::max(0, cy - radius); y <= std::min(map.rows - 1, cy + radius); ++y)
    for (int x = std::max(0, cx - radius); x <= std::min(map.cols - 1, cx + radius); ++x) {
      const cv::Vec2f d = map.at<cv::Vec2f>(y, x);
      if (d[0] > 0 && d[1] < best_variance) {
        best = d[0];
        best_variance = d[1];
      }
    }
  return best;
}

}  // namespace

FeatureAlignment alignByFeatures(const Keyframe& a, const Keyframe& b,
                                 const FeatureAlignmentOptions& options) {
  FeatureAlignment result;
  if (a.reference->idepth[0].empty() || b.reference->idepth[0].empty()) return result;
  const Features fa = detect(*a.frame, options.features);
  const Features fb = detect(*b.frame, options.features);
  if (fa.keypoints.size() < 2 || fb.keypoints.size() < 2) return result;
  std::vector<std::vector<cv::DMatch>> knn;
  cv::BFMatcher(cv::NORM_HAMMING).knnMatch(fa.descriptors, fb.descriptors, knn, 2);

  const PinholeCamera& ca = a.frame->camera();
  std::vector<cv::Point3f> points_a;
  std::vector<cv::Point2f> pixels_b;
  for (const auto& m : knn) {
    if (m.size() < 2 || m[0].distance > options.ratio * m[1].distance) continue;
    const cv::Point2f pa = fa.keypoints[static_cast<size_t>(m[0].queryIdx)].pt;
    const float idepth = idepthNear(*a.reference, pa, options.depth_radius_px);
    if (idepth <= 0) continue;
    const float z = 1.0f / idepth;
    points_a.emplace_back(static_cast<float>((pa.x - ca.cx) / ca.fx) * z,
                          static_cast<float>((pa.y - ca.cy) / ca.fy) * z, z);
    pixels_b.push_back(fb.keypoints[static_cast<size_t>(m[0].trainIdx)].pt);
  }
  result.matches = static_cast<int>(points_a.size());
  if (result.matches < options.min_inliers) return result;

  const PinholeCamera& cb = b.frame->camera();
  const cv::Matx33d k(cb.fx, 0, cb.cx, 0, cb.fy, cb.cy, 0, 0, 1);
  cv::Mat rvec, tvec;
  std::vector<int> inliers;
  if (!cv::solvePnPRansac(points_a, pixels_b, k, cv::noArray(), rvec, tvec, false,
                          options.ransac_iterations, static_cast<float>(options.ransac_px), 0.999,
                          inliers))
    return result;
  result.inliers = static_cast<int>(inliers.size());
  if (result.inliers < options.min_inliers) return result;

  cv::Mat rotation_cv;
  cv::Rodrigues(rvec, rotation_cv);
  Eigen::Matrix3d rotation;
  Eigen::Vector3d translation;
  cv::cv2eigen(rotation_cv, rotation);
  cv::cv2eigen(tvec, translation);

  // PnP's translation is in A's units; B's depth at the inliers says how long they are in B's.
  std::vector<double> ratios;
  for (int i : inliers) {
    const auto index = static_cast<size_t>(i);
    const float idepth_b = idepthNear(*b.reference, pixels_b[index], options.depth_radius_px);
    const Eigen::Vector3d pa(points_a[index].x, points_a[index].y, points_a[index].z);
    const double z_in_a_units = (rotation * pa + translation).z();
    if (idepth_b > 0 && z_in_a_units > 0) ratios.push_back(1.0 / idepth_b / z_in_a_units);
  }
  if (static_cast<int>(ratios.size()) < options.min_scale_points) return result;
  const auto middle = ratios.begin() + static_cast<std::ptrdiff_t>(ratios.size() / 2);
  std::nth_element(ratios.begin(), middle, ratios.end());
  const double scale = *middle;
  result.b_from_a = Sim3(Eigen::Quaterniond(rotation), scale * translation, scale);
  result.valid = true;
  return result;
}

}  // namespace semap::slam
