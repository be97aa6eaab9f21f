// Rigid (SE3) and similarity (Sim3) transforms on Eigen, named by the frames they map:
// `world_from_camera * p_camera = p_world`, so `a_from_c = a_from_b * b_from_c` reads right.
// Rotations are unit quaternions, kept normalised by every operation.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace semap {

// Tangent vectors, translation part first (as Sophus): SE3 (rho, omega), Sim3 (rho, omega,
// sigma) with sigma = log(scale). exp maps them to transforms; T * exp(x) * T^-1 =
// exp(T.adjoint() * x).
using Vector6d = Eigen::Matrix<double, 6, 1>;
using Vector7d = Eigen::Matrix<double, 7, 1>;
using Matrix6d = Eigen::Matrix<double, 6, 6>;
using Matrix7d = Eigen::Matrix<double, 7, 7>;

// The skew-symmetric matrix of `v`: hat(v) * w = v.cross(w).
Eigen::Matrix3d hat(const Eigen::Vector3d& v);
// Rotation group exp/log (axis-angle vectors), stable near zero angle.
Eigen::Quaterniond expRotation(const Eigen::Vector3d& omega);
Eigen::Vector3d logRotation(const Eigen::Quaterniond& rotation);

class SE3 {
 public:
  SE3() = default;
  SE3(const Eigen::Quaterniond& rotation, const Eigen::Vector3d& translation)
      : rotation_(rotation.normalized()), translation_(translation) {}
  // From a 4x4 homogeneous matrix whose top-left block is a rotation.
  static SE3 fromMatrix(const Eigen::Matrix4d& m);

  const Eigen::Quaterniond& rotation() const { return rotation_; }
  const Eigen::Vector3d& translation() const { return translation_; }
  Eigen::Matrix3d rotationMatrix() const { return rotation_.toRotationMatrix(); }
  Eigen::Matrix4d matrix() const;

  static SE3 exp(const Vector6d& tangent);
  Vector6d log() const;
  Matrix6d adjoint() const;

  SE3 inverse() const;
  SE3 operator*(const SE3& other) const;
  Eigen::Vector3d operator*(const Eigen::Vector3d& point) const {
    return rotation_ * point + translation_;
  }

 private:
  Eigen::Quaterniond rotation_ = Eigen::Quaterniond::Identity();
  Eigen::Vector3d translation_ = Eigen::Vector3d::Zero();
};

class Sim3 {
 public:
  Sim3() = default;
  Sim3(const Eigen::Quaterniond& rotation, const Eigen::Vector3d& translation, double scale)
      : rotation_(rotation.normalized()), translation_(translation), scale_(scale) {}
  explicit Sim3(const SE3& rigid) : Sim3(rigid.rotation(), rigid.translation(), 1.0) {}

  const Eigen::Quaterniond& rotation() const { return rotation_; }
  const Eigen::Vector3d& translation() const { return translation_; }
  double scale() const { return scale_; }
  Eigen::Matrix4d matrix() const;

  // The rigid part, dropping the scale.
  SE3 rigid() const { return SE3(rotation_, translation_); }

  static Sim3 exp(const Vector7d& tangent);
  Vector7d log() const;
  Matrix7d adjoint() const;

  Sim3 inverse() const;
  Sim3 operator*(const Sim3& other) const;
  Eigen::Vector3d operator*(const Eigen::Vector3d& point) const {
    return scale_ * (rotation_ * point) + translation_;
  }

 private:
  Eigen::Quaterniond rotation_ = Eigen::Quaterniond::Identity();
  Eigen::Vector3d translation_ = Eigen::Vector3d::Zero();
  double scale_ = 1.0;
};

// Rotation angle of `rotation` in radians, in [0, pi].
double rotationAngle(const Eigen::Quaterniond& rotation);

}  // namespace semap
