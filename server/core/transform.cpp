#include "core/transform.h"

#include <cmath>

namespace semap {
namespace {

// Below this angle (radians) the closed forms lose precision; their Taylor series are used.
constexpr double kSmallAngle = 1e-8;
// Below this |log scale| the Sim3 closed forms do the same.
constexpr double kSmallLogScale = 1e-8;

// V in SE3's exp: t = V * rho, V = I + (1 - cos t)/t^2 W + (t - sin t)/t^3 W^2, W = hat(omega).
Eigen::Matrix3d se3LeftJacobian(const Eigen::Vector3d& omega) {
  const double theta = omega.norm();
  const Eigen::Matrix3d w = hat(omega);
  if (theta < kSmallAngle) return Eigen::Matrix3d::Identity() + 0.5 * w + w * w / 6.0;
  const double theta2 = theta * theta;
  return Eigen::Matrix3d::Identity() + (1.0 - std::cos(theta)) / theta2 * w +
         (theta - std::sin(theta)) / (theta2 * theta) * w * w;
}

// W in Sim3's exp: t = W * rho (the closed form of integral_0^1 e^(sigma s) R(s omega) ds).
Eigen::Matrix3d sim3TranslationJacobian(const Eigen::Vector3d& omega, double sigma) {
  const double theta = omega.norm();
  const Eigen::Matrix3d w = hat(omega);
  const double scale = std::exp(sigma);
  double a, b, c;
  if (std::abs(sigma) < kSmallLogScale) {
    c = 1.0;
    if (theta < kSmallAngle) {
      a = 0.5;
      b = 1.0 / 6.0;
    } else {
      a = (1.0 - std::cos(theta)) / (theta * theta);
      b = (theta - std::sin(theta)) / (theta * theta * theta);
    }
  } else {
    c = (scale - 1.0) / sigma;
    const double sigma2 = sigma * sigma;
    if (theta < kSmallAngle) {
      a = ((sigma - 1.0) * scale + 1.0) / sigma2;
      b = (scale * 0.5 * sigma2 + scale - 1.0 - sigma * scale) / (sigma2 * sigma);
    } else {
      const double theta2 = theta * theta;
      const double s_sin = scale * std::sin(theta);
      const double s_cos = scale * std::cos(theta);
      const double denominator = theta2 + sigma2;
      a = (s_sin * sigma + (1.0 - s_cos) * theta) / (theta * denominator);
      b = (c - ((s_cos - 1.0) * sigma + s_sin * theta) / denominator) / theta2;
    }
  }
  return a * w + b * w * w + c * Eigen::Matrix3d::Identity();
}

}  // namespace

Eigen::Matrix3d hat(const Eigen::Vector3d& v) {
  Eigen::Matrix3d m;
  m << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return m;
}

Eigen::Quaterniond expRotation(const Eigen::Vector3d& omega) {
  const double theta = omega.norm();
  const double half = 0.5 * theta;
  // sin(theta/2)/theta, by its series near zero.
  const double k = theta < kSmallAngle ? 0.5 - theta * theta / 48.0 : std::sin(half) / theta;
  return Eigen::Quaterniond(std::cos(half), k * omega.x(), k * omega.y(), k * omega.z())
      .normalized();
}

Eigen::Vector3d logRotation(const Eigen::Quaterniond& rotation) {
  Eigen::Quaterniond q = rotation.normalized();
  if (q.w() < 0) q.coeffs() = -q.coeffs();  // the shorter way round, angle in [0, pi]
  const double n = q.vec().norm();
  if (n < kSmallAngle) return 2.0 * q.vec() / q.w();
  return 2.0 * std::atan2(n, q.w()) / n * q.vec();
}

SE3 SE3::exp(const Vector6d& tangent) {
  const Eigen::Vector3d omega = tangent.tail<3>();
  return SE3(expRotation(omega), se3LeftJacobian(omega) * tangent.head<3>());
}

Vector6d SE3::log() const {
  const Eigen::Vector3d omega = logRotation(rotation_);
  Vector6d tangent;
  tangent.head<3>() = se3LeftJacobian(omega).inverse() * translation_;
  tangent.tail<3>() = omega;
  return tangent;
}

Matrix6d SE3::adjoint() const {
  const Eigen::Matrix3d r = rotationMatrix();
  Matrix6d ad = Matrix6d::Zero();
  ad.topLeftCorner<3, 3>() = r;
  ad.topRightCorner<3, 3>() = hat(translation_) * r;
  ad.bottomRightCorner<3, 3>() = r;
  return ad;
}

Sim3 Sim3::exp(const Vector7d& tangent) {
  const Eigen::Vector3d omega = tangent.segment<3>(3);
  const double sigma = tangent[6];
  return Sim3(expRotation(omega), sim3TranslationJacobian(omega, sigma) * tangent.head<3>(),
              std::exp(sigma));
}

Vector7d Sim3::log() const {
  const Eigen::Vector3d omega = logRotation(rotation_);
  const double sigma = std::log(scale_);
  Vector7d tangent;
  tangent.head<3>() = sim3TranslationJacobian(omega, sigma).inverse() * translation_;
  tangent.segment<3>(3) = omega;
  tangent[6] = sigma;
  return tangent;
}

Matrix7d Sim3::adjoint() const {
  const Eigen::Matrix3d r = rotation_.toRotationMatrix();
  Matrix7d ad = Matrix7d::Zero();
  ad.topLeftCorner<3, 3>() = scale_ * r;
  ad.block<3, 3>(0, 3) = hat(translation_) * r;
  ad.block<3, 1>(0, 6) = -translation_;
  ad.block<3, 3>(3, 3) = r;
  ad(6, 6) = 1.0;
  return ad;
}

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
