#include "slam/feature_alignment.h"

#include <algorithm>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>
#include <opencv2/features2d.hpp>

namespace semap::slam {
namespace {

// The inverse depth of smallest variance within `radius` of `p` in `map` (a keyframe's
// FinalDepth::denseIdepth()), or 0 if none.
float idepthNear(const cv::Mat& map, const cv::Point2f& p, int radius) {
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

// PnP of keyframe A's matched corners (lifted with A's depth) in image B.
struct PnpResult {
  Eigen::Matrix3d rotation;  // b_from_a
  Eigen::Vector3d translation;
  std::vector<cv::Point3f> points_a;  // inliers: in A's camera, A's units
  std::vector<cv::Point2f> pixels_b;
  int matches = 0;
  bool valid = false;
};

PnpResult placeInB(const Keyframe& a, const OrbFeatures& fa, const OrbFeatures& fb,
                   const PinholeCamera& cb, const FeatureAlignmentOptions& options) {
  PnpResult result;
  if (fa.keypoints.size() < 2 || fb.keypoints.size() < 2) return result;
  const cv::Mat depth_a = a.depth->denseIdepth();
  std::vector<std::vector<cv::DMatch>> knn;
  cv::BFMatcher(cv::NORM_HAMMING).knnMatch(fa.descriptors, fb.descriptors, knn, 2);

  const PinholeCamera& ca = a.frame->camera();
  std::vector<cv::Point3f> points_a;
  std::vector<cv::Point2f> pixels_b;
  for (const auto& m : knn) {
    if (m.size() < 2 || m[0].distance > options.ratio * m[1].distance) continue;
    const cv::Point2f pa = fa.keypoints[static_cast<size_t>(m[0].queryIdx)].pt;
    const float idepth = idepthNear(depth_a, pa, options.depth_radius_px);
    if (idepth <= 0) continue;
    const float z = 1.0f / idepth;
    points_a.emplace_back(static_cast<float>((pa.x - ca.cx) / ca.fx) * z,
                          static_cast<float>((pa.y - ca.cy) / ca.fy) * z, z);
    pixels_b.push_back(fb.keypoints[static_cast<size_t>(m[0].trainIdx)].pt);
  }
  result.matches = static_cast<int>(points_a.size());
  if (result.matches < options.min_inliers) return result;

  const cv::Matx33d k(cb.fx, 0, cb.cx, 0, cb.fy, cb.cy, 0, 0, 1);
  cv::Mat rvec, tvec;
  std::vector<int> inliers;
  if (!cv::solvePnPRansac(points_a, pixels_b, k, cv::noArray(), rvec, tvec, false,
                          options.ransac_iterations, static_cast<float>(options.ransac_px), 0.999,
                          inliers, cv::SOLVEPNP_AP3P) ||
      static_cast<int>(inliers.size()) < options.min_inliers)
    return result;
  // AP3P's minimal solutions survive RANSAC on planes where the default solver's do not
  // (a tiled wall 25 degrees round: 84 inliers of 129 against none); the pose is then
  // refined on all inliers.
  std::vector<cv::Point3f> inlier_points;
  std::vector<cv::Point2f> inlier_pixels;
  for (const int i : inliers) {
    inlier_points.push_back(points_a[static_cast<size_t>(i)]);
    inlier_pixels.push_back(pixels_b[static_cast<size_t>(i)]);
  }
  cv::solvePnPRefineLM(inlier_points, inlier_pixels, k, cv::noArray(), rvec, tvec);
  cv::Mat rotation_cv;
  cv::Rodrigues(rvec, rotation_cv);
  cv::cv2eigen(rotation_cv, result.rotation);
  cv::cv2eigen(tvec, result.translation);
  // Inliers behind B's camera project to mirrored pixels that may still fit: on a plane
  // (a tiled wall) RANSAC can settle on such a flipped pose. Only points in front count.
  for (size_t i = 0; i < inlier_points.size(); ++i) {
    const cv::Point3f& q = inlier_points[i];
    if ((result.rotation * Eigen::Vector3d(q.x, q.y, q.z) + result.translation).z() <= 0) continue;
    result.points_a.push_back(q);
    result.pixels_b.push_back(inlier_pixels[i]);
  }
  result.valid = static_cast<int>(result.points_a.size()) >= options.min_inliers;
  return result;
}

}  // namespace

OrbFeatures detectOrb(const Frame& frame, int count) {
  cv::Mat grey;
  frame.grey().convertTo(grey, CV_8U);
  OrbFeatures f;
  cv::ORB::create(count)->detectAndCompute(grey, cv::noArray(), f.keypoints, f.descriptors);
  return f;
}

FeaturePlacement placeByFeatures(const Keyframe& keyframe, const OrbFeatures& keyframe_features,
                                 const OrbFeatures& frame_features,
                                 const PinholeCamera& frame_camera,
                                 const FeatureAlignmentOptions& options) {
  const PnpResult pnp =
      placeInB(keyframe, keyframe_features, frame_features, frame_camera, options);
  FeaturePlacement result;
  result.matches = pnp.matches;
  result.inliers = static_cast<int>(pnp.points_a.size());
  if (!pnp.valid) return result;
  result.frame_from_keyframe = SE3(Eigen::Quaterniond(pnp.rotation), pnp.translation);
  result.valid = true;
  return result;
}

FeatureAlignment alignByFeatures(const Keyframe& a, const Keyframe& b,
                                 const FeatureAlignmentOptions& options) {
  FeatureAlignment result;
  const PnpResult pnp = placeInB(a, detectOrb(*a.frame, options.features),
                                 detectOrb(*b.frame, options.features), b.frame->camera(), options);
  result.matches = pnp.matches;
  result.inliers = static_cast<int>(pnp.points_a.size());
  if (!pnp.valid) return result;

  // PnP's translation is in A's units; B's depth at the inliers says how long they are in B's.
  const cv::Mat depth_b = b.depth->denseIdepth();
  std::vector<double> ratios;
  for (size_t i = 0; i < pnp.points_a.size(); ++i) {
    const float idepth_b = idepthNear(depth_b, pnp.pixels_b[i], options.depth_radius_px);
    const Eigen::Vector3d pa(pnp.points_a[i].x, pnp.points_a[i].y, pnp.points_a[i].z);
    const double z_in_a_units = (pnp.rotation * pa + pnp.translation).z();
    if (idepth_b > 0 && z_in_a_units > 0) ratios.push_back(1.0 / idepth_b / z_in_a_units);
  }
  if (static_cast<int>(ratios.size()) < options.min_scale_points) return result;
  const auto middle = ratios.begin() + static_cast<std::ptrdiff_t>(ratios.size() / 2);
  std::nth_element(ratios.begin(), middle, ratios.end());
  const double scale = *middle;
  result.b_from_a = Sim3(Eigen::Quaterniond(pnp.rotation), scale * pnp.translation, scale);
  result.valid = true;
  return result;
}

}  // namespace semap::slam
