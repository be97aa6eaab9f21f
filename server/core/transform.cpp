#include "core/transform.h"

#include <cmath>

namespace semap {

SE3 SE3::fromMatrix(const Eigen::Matrix4d& m) {
  return SE3(Eigen::Quaterniond(Eigen::Matrix3d(m.topLeftCorner<3, 3>())),
             m.topRightCorner<3, 1>());
}

Eigen::Matrix4d SE3::matrix() const {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.topLeftCorner<3, 3>() = rotationMatrix();
  m.topRightCorner<3, 1>() = translation_;
  return m;
}

SE3 SE3::inverse() const {
  const Eigen::Quaterniond inverse_rotation = rotation_.conjugate();
  return SE3(inverse_rotation, -(inverse_rotation * translation_));
}

SE3 SE3::operator*(const SE3& other) const {
  return SE3(rotation_ * other.rotation_, rotation_ * other.translation_ + translation_);
}

Eigen::Matrix4d Sim3::matrix() const {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.topLeftCorner<3, 3>() = scale_ * rotation_.toRotationMatrix();
  m.topRightCorner<3, 1>() = translation_;
  return m;
}

Sim3 Sim3::inverse() const {
  const Eigen::Quaterniond inverse_rotation = rotation_.conjugate();
  const double inverse_scale = 1.0 / scale_;
  return Sim3(inverse_rotation, -inverse_scale * (inverse_rotation * translation_), inverse_scale);
}

Sim3 Sim3::operator*(const Sim3& other) const {
  return Sim3(rotation_ * other.rotation_, scale_ * (rotation_ * other.translation_) + translation_,
              scale_ * other.scale_);
}

double rotationAngle(const Eigen::Quaterniond& rotation) {
  const Eigen::Quaterniond q = rotation.normalized();
  return 2.0 * std::atan2(q.vec().norm(), std::abs(q.w()));
}

}  // namespace semap
