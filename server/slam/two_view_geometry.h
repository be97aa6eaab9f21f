// Small pieces of two-view geometry shared by the two-view initialiser and the
// self-calibration's reconstruction.
#pragma once

#include <Eigen/Core>
#include <opencv2/core.hpp>
#include <optional>

#include "core/transform.h"

namespace semap::slam {

// OpenCV's rotation matrix and translation vector (CV_64F, as recoverPose and Rodrigues give
// them) as a pose.
SE3 poseFromCv(const cv::Mat& rotation, const cv::Mat& translation);

// The point two normalised rays (x/z, y/z) in two posed views (camera_from_world) meet at, by
// linear triangulation (DLT); nullopt where they meet at infinity. Unchecked: the caller tests
// depth, reprojection and angle as it needs.
std::optional<Eigen::Vector3d> linearTriangulation(const Eigen::Vector2d& ray1, const SE3& pose1,
                                                   const Eigen::Vector2d& ray2, const SE3& pose2);

}  // namespace semap::slam
