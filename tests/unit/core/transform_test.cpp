// SE3 and Sim3: composition, inverse, action on points, matrix form.
#include "core/transform.h"

#include <gtest/gtest.h>

#include <random>

namespace semap {
namespace {

Eigen::Quaterniond randomRotation(std::mt19937& rng) {
  std::normal_distribution<double> n(0, 1);
  return Eigen::Quaterniond(n(rng), n(rng), n(rng), n(rng)).normalized();
}

TEST(Transform, Se3InverseAndComposition) {
  std::mt19937 rng(1);
  std::normal_distribution<double> n(0, 1);
  for (int i = 0; i < 20; ++i) {
    const SE3 a(randomRotation(rng), {n(rng), n(rng), n(rng)});
    const SE3 b(randomRotation(rng), {n(rng), n(rng), n(rng)});
    const Eigen::Vector3d p(n(rng), n(rng), n(rng));
    EXPECT_LT(((a * a.inverse()) * p - p).norm(), 1e-12);
    EXPECT_LT(((a * b) * p - a * (b * p)).norm(), 1e-12);
    EXPECT_LT(((a * b).matrix() - a.matrix() * b.matrix()).norm(), 1e-12);
    EXPECT_LT((SE3::fromMatrix(a.matrix()).matrix() - a.matrix()).norm(), 1e-12);
  }
}

TEST(Transform, Sim3InverseAndComposition) {
  std::mt19937 rng(2);
  std::normal_distribution<double> n(0, 1);
  for (int i = 0; i < 20; ++i) {
    const Sim3 a(randomRotation(rng), {n(rng), n(rng), n(rng)}, std::exp(n(rng)));
    const Sim3 b(randomRotation(rng), {n(rng), n(rng), n(rng)}, std::exp(n(rng)));
    const Eigen::Vector3d p(n(rng), n(rng), n(rng));
    EXPECT_LT(((a.inverse() * a) * p - p).norm(), 1e-10);
    EXPECT_LT(((a * b) * p - a * (b * p)).norm(), 1e-10);
    EXPECT_LT(((a * b).matrix() - a.matrix() * b.matrix()).norm(), 1e-10);
    EXPECT_NEAR((a * b).scale(), a.scale() * b.scale(), 1e-12);
  }
}

TEST(Transform, RotationAngle) {
  EXPECT_NEAR(rotationAngle(Eigen::Quaterniond(Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitY()))),
              0.3, 1e-12);
  // q and -q are the same rotation.
  Eigen::Quaterniond q(Eigen::AngleAxisd(2.5, Eigen::Vector3d::UnitX()));
  q.coeffs() *= -1;
  EXPECT_NEAR(rotationAngle(q), 2.5, 1e-12);
}

}  // namespace
}  // namespace semap

namespace semap {
namespace {

Vector7d randomSim3Tangent(std::mt19937& rng, double rotation_scale) {
  std::normal_distribution<double> n(0, 1);
  Vector7d x;
  for (int k = 0; k < 7; ++k) x[k] = n(rng);
  x.segment<3>(3) *= rotation_scale;
  // log returns angles in [0, pi]: keep the test's rotations inside that range.
  if (x.segment<3>(3).norm() > 3.0) x.segment<3>(3) *= 3.0 / x.segment<3>(3).norm();
  x[6] *= 0.5;
  return x;
}

TEST(Lie, Se3ExpLogRoundTrip) {
  std::mt19937 rng(5);
  for (double rotation_scale : {0.0, 1e-10, 1e-4, 0.5, 1.5}) {
    for (int i = 0; i < 20; ++i) {
      const Vector6d x = randomSim3Tangent(rng, rotation_scale).head<6>();
      const Vector6d y = SE3::exp(x).log();
      EXPECT_LT((x - y).norm(), 1e-9) << "rotation scale " << rotation_scale;
    }
  }
}

TEST(Lie, Sim3ExpLogRoundTrip) {
  std::mt19937 rng(6);
  for (double rotation_scale : {0.0, 1e-10, 1e-4, 0.5, 1.5}) {
    for (int i = 0; i < 20; ++i) {
      Vector7d x = randomSim3Tangent(rng, rotation_scale);
      if (i == 0) x[6] = 0;  // exactly rigid
      const Vector7d y = Sim3::exp(x).log();
      EXPECT_LT((x - y).norm(), 1e-8) << "rotation scale " << rotation_scale;
    }
  }
}

// exp is the flow of the generator: d/dh exp(h x) p at h = 0 must equal the generator applied
// to p (x_rho + omega x p + sigma p), checked by central differences.
TEST(Lie, Sim3ExpDerivativeAtIdentity) {
  std::mt19937 rng(7);
  for (int i = 0; i < 10; ++i) {
    const Vector7d x = randomSim3Tangent(rng, 1.0);
    const Eigen::Vector3d p(0.3, -1.2, 2.0);
    const double h = 1e-6;
    const Eigen::Vector3d numeric = (Sim3::exp(h * x) * p - Sim3::exp(-h * x) * p) / (2 * h);
    const Eigen::Vector3d analytic = x.head<3>() + x.segment<3>(3).cross(p) + x[6] * p;
    EXPECT_LT((numeric - analytic).norm(), 1e-6);
  }
}

TEST(Lie, AdjointMovesTangentsAcross) {
  std::mt19937 rng(8);
  std::normal_distribution<double> n(0, 1);
  for (int i = 0; i < 20; ++i) {
    const Sim3 t = Sim3::exp(randomSim3Tangent(rng, 1.0));
    const Vector7d x = 0.3 * randomSim3Tangent(rng, 1.0);
    const Sim3 left = t * Sim3::exp(x) * t.inverse();
    const Sim3 right = Sim3::exp(t.adjoint() * x);
    EXPECT_LT((left.matrix() - right.matrix()).norm(), 1e-9);

    const SE3 r = t.rigid();
    const Vector6d y = x.head<6>();
    EXPECT_LT(
        ((r * SE3::exp(y) * r.inverse()).matrix() - SE3::exp(r.adjoint() * y).matrix()).norm(),
        1e-9);
  }
}

}  // namespace
}  // namespace semap
