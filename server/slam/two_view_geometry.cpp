#include "slam/two_view_geometry.h"

#include <Eigen/SVD>
#include <cmath>

namespace semap::slam {

SE3 poseFromCv(const cv::Mat& rotation, const cv::Mat& translation) {
  Eigen::Matrix3d r;
  Eigen::Vector3d t;
  for (int i = 0; i < 3; ++i) {
    t[i] = translation.at<double>(i);
    for (int j = 0; j < 3; ++j) r(i, j) = rotation.at<double>(i, j);
  }
  return SE3(Eigen::Quaterniond(r), t);
}

std::optional<Eigen::Vector3d> linearTriangulation(const Eigen::Vector2d& ray1, const SE3& pose1,
                                                   const Eigen::Vector2d& ray2, const SE3& pose2) {
  const Eigen::Matrix<double, 3, 4> p1 = pose1.matrix().topRows<3>();
  const Eigen::Matrix<double, 3, 4> p2 = pose2.matrix().topRows<3>();
  Eigen::Matrix4d m;
  m.row(0) = ray1.x() * p1.row(2) - p1.row(0);
  m.row(1) = ray1.y() * p1.row(2) - p1.row(1);
  m.row(2) = ray2.x() * p2.row(2) - p2.row(0);
  m.row(3) = ray2.y() * p2.row(2) - p2.row(1);
  const Eigen::Vector4d h =
      Eigen::JacobiSVD<Eigen::Matrix4d>(m, Eigen::ComputeFullV).matrixV().col(3);
  if (std::abs(h.w()) < 1e-12) return std::nullopt;
  return Eigen::Vector3d(h.head<3>() / h.w());
}

}  // namespace semap::slam
