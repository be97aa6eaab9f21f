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
