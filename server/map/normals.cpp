#include "map/normals.h"

#include <Eigen/Eigenvalues>
#include <cmath>
#include <stdexcept>

namespace semap::map {

cv::Mat normalsFromInverseDepth(const cv::Mat& inverse_depth, const PinholeCamera& camera,
                                const NormalOptions& options) {
  if (inverse_depth.type() != CV_32F || inverse_depth.cols != camera.width ||
      inverse_depth.rows != camera.height)
    throw std::invalid_argument("normals: inverse depth must be CV_32F of the camera's size");
  cv::Mat normals(inverse_depth.size(), CV_32FC3, cv::Scalar(0, 0, 0));
  const int r = options.radius_px;
  for (int y = 0; y < inverse_depth.rows; ++y)
    for (int x = 0; x < inverse_depth.cols; ++x) {
      const float d0 = inverse_depth.at<float>(y, x);
      if (!(d0 > 0)) continue;
      const double z0 = 1.0 / d0;
      Eigen::Vector3d sum = Eigen::Vector3d::Zero();
      Eigen::Matrix3d outer = Eigen::Matrix3d::Zero();
      int n = 0;
      for (int dy = -r; dy <= r; ++dy)
        for (int dx = -r; dx <= r; ++dx) {
          const int u = x + dx, v = y + dy;
          if (u < 0 || v < 0 || u >= inverse_depth.cols || v >= inverse_depth.rows) continue;
          const float d = inverse_depth.at<float>(v, u);
          if (!(d > 0)) continue;
          const double z = 1.0 / d;
          if (std::abs(z - z0) > options.max_depth_step * z0) continue;
          const Eigen::Vector3d p = camera.unproject(u, v, z);
          sum += p;
          outer += p * p.transpose();
          ++n;
        }
      if (n < options.min_neighbours) continue;
      const Eigen::Vector3d mean = sum / n;
      const Eigen::Matrix3d covariance = outer / n - mean * mean.transpose();
      const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver(covariance);
      Eigen::Vector3d normal = solver.eigenvectors().col(0);  // smallest eigenvalue first
      // A line of pixels (one row of texture) fits no plane: its two smallest eigenvalues
      // are both near zero.
      if (solver.eigenvalues()(1) < 1e-12) continue;
      if (normal.dot(camera.unproject(x, y, z0)) > 0) normal = -normal;
      normals.at<cv::Vec3f>(y, x) =
          cv::Vec3f(static_cast<float>(normal.x()), static_cast<float>(normal.y()),
                    static_cast<float>(normal.z()));
    }
  return normals;
}

}  // namespace semap::map
