// Trajectory error: Umeyama recovers a known similarity, ATE of a transformed copy is zero,
// association honours the tolerance, TUM files are parsed strictly.
#include "eval/trajectory_error.h"

#include <gtest/gtest.h>

#include <random>

namespace semap::eval {
namespace {

std::vector<TimedPose> randomTrajectory(int n, uint32_t seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> step(0, 0.05);
  std::vector<TimedPose> poses;
  Eigen::Vector3d p = Eigen::Vector3d::Zero();
  Eigen::Quaterniond q = Eigen::Quaterniond::Identity();
  for (int i = 0; i < n; ++i) {
    p += Eigen::Vector3d(0.03 + step(rng), step(rng), step(rng));
    q = (q * Eigen::Quaterniond(Eigen::AngleAxisd(step(rng), Eigen::Vector3d::UnitY())))
            .normalized();
    poses.push_back({i / 30.0, SE3(q, p)});
  }
  return poses;
}

const Sim3 kKnown(Eigen::Quaterniond(Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized())),
                  Eigen::Vector3d(1.5, -2.0, 0.25), 3.7);

std::vector<TimedPose> transformed(const std::vector<TimedPose>& poses, const Sim3& s) {
  std::vector<TimedPose> out;
  for (const TimedPose& p : poses)
    out.push_back({p.t_s, SE3(s.rotation() * p.world_from_camera.rotation(),
                              s * p.world_from_camera.translation())});
  return out;
}

TEST(Umeyama, RecoversAKnownSim3) {
  std::mt19937 rng(4);
  std::normal_distribution<double> n(0, 2);
  std::vector<Eigen::Vector3d> from, to;
  for (int i = 0; i < 50; ++i) {
    from.emplace_back(n(rng), n(rng), n(rng));
    to.push_back(kKnown * from.back());
  }
  const Sim3 found = umeyamaAlignment(from, to, true);
  EXPECT_NEAR(found.scale(), kKnown.scale(), 1e-9);
  EXPECT_LT((found.translation() - kKnown.translation()).norm(), 1e-9);
  EXPECT_LT(rotationAngle(found.rotation().conjugate() * kKnown.rotation()), 1e-9);
  // Without scale, the rotation is still right for a pure rigid motion.
  std::vector<Eigen::Vector3d> rigid;
  const Sim3 rigid_known(kKnown.rotation(), kKnown.translation(), 1.0);
  for (const auto& p : from) rigid.push_back(rigid_known * p);
  const Sim3 se3 = umeyamaAlignment(from, rigid, false);
  EXPECT_DOUBLE_EQ(se3.scale(), 1.0);
  EXPECT_LT((se3.translation() - kKnown.translation()).norm(), 1e-9);
  EXPECT_THROW(umeyamaAlignment({from[0]}, {to[0]}, true), std::invalid_argument);
}

TEST(TrajectoryError, ZeroForAScaledRotatedShiftedCopy) {
  const auto gt = randomTrajectory(200, 1);
  const auto estimate = transformed(gt, kKnown.inverse());
  const TrajectoryError e = evaluateTrajectory(estimate, gt);
  EXPECT_EQ(e.pairs, 200u);
  EXPECT_LT(e.ate_rmse_m, 1e-9);
  EXPECT_LT(e.ate_max_m, 1e-9);
  EXPECT_LT(e.rpe_translation_rmse_m, 1e-9);
  EXPECT_LT(e.rpe_rotation_mean_deg, 1e-6);
  EXPECT_NEAR(e.gt_from_estimate.scale(), kKnown.scale(), 1e-9);
  EXPECT_GT(e.ground_truth_length_m, 5.0);
  // Without alignment the same copy is far off; SE3 alignment cannot fix the scale.
  EXPECT_GT(evaluateTrajectory(estimate, gt, {.alignment = Alignment::None}).ate_rmse_m, 1.0);
  EXPECT_GT(evaluateTrajectory(estimate, gt, {.alignment = Alignment::SE3}).ate_rmse_m, 0.1);
}

TEST(TrajectoryError, KnownOffsetGivesKnownError) {
  auto gt = randomTrajectory(100, 2);
  auto estimate = gt;
  // Alternate +-5 cm along z: mean-free, so no alignment can remove it; ATE is 5 cm.
  for (size_t i = 0; i < estimate.size(); ++i) {
    const SE3& p = estimate[i].world_from_camera;
    estimate[i].world_from_camera =
        SE3(p.rotation(), p.translation() + Eigen::Vector3d(0, 0, i % 2 ? 0.05 : -0.05));
  }
  const TrajectoryError e = evaluateTrajectory(estimate, gt, {.alignment = Alignment::SE3});
  EXPECT_NEAR(e.ate_rmse_m, 0.05, 2e-3);
  EXPECT_NEAR(e.ate_median_m, 0.05, 2e-3);
}

TEST(Associate, MatchesWithinToleranceOnce) {
  std::vector<TimedPose> est = {{0.00, {}}, {0.10, {}}, {0.205, {}}, {0.5, {}}};
  std::vector<TimedPose> gt = {{0.001, {}}, {0.099, {}}, {0.2, {}}, {0.21, {}}, {0.9, {}}};
  const auto pairs = associate(est, gt, 0.02);
  ASSERT_EQ(pairs.size(), 3u);
  EXPECT_EQ(pairs[0], (std::pair<size_t, size_t>{0, 0}));
  EXPECT_EQ(pairs[1], (std::pair<size_t, size_t>{1, 1}));
  EXPECT_EQ(pairs[2].first, 2u);  // 0.205: 0.2 and 0.21 are equally close; one is taken
  EXPECT_THROW(evaluateTrajectory(est, {{5.0, {}}}), std::invalid_argument);
}

TEST(TumFiles, ParsesCommentsAndRejectsGarbageWithTheLine) {
  const auto poses =
      parseTumTrajectory("# header\n\n1.0 1 2 3 0 0 0 1\n2.0 1 2 3 0 0 0.7071068 0.7071068\n", "t");
  ASSERT_EQ(poses.size(), 2u);
  EXPECT_NEAR(rotationAngle(poses[1].world_from_camera.rotation()), M_PI / 2, 1e-6);
  auto message = [](const std::string& text) {
    try {
      parseTumTrajectory(text, "f.txt");
    } catch (const std::runtime_error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_EQ(message("1 2 3\n").rfind("f.txt:1:", 0), 0u);
  EXPECT_EQ(message("1 0 0 0 0 0 0 1\n2 0 0 0 0 0 0 0\n").rfind("f.txt:2: zero quaternion", 0), 0u);
  EXPECT_EQ(
      message("2 0 0 0 0 0 0 1\n1 0 0 0 0 0 0 1\n").rfind("f.txt:2: timestamps go backwards", 0),
      0u);
  EXPECT_EQ(message("1 nan 0 0 0 0 0 1\n").rfind("f.txt:1:", 0), 0u);
}

TEST(TumFiles, WriteThenReadRoundTrips) {
  const auto poses = randomTrajectory(20, 3);
  const auto file = std::filesystem::temp_directory_path() /
                    ("semap-traj-" + std::to_string(::getpid()) + ".txt");
  writeTumTrajectory(file, poses);
  const auto back = readTumTrajectory(file);
  ASSERT_EQ(back.size(), poses.size());
  for (size_t i = 0; i < poses.size(); ++i)
    EXPECT_LT(
        (back[i].world_from_camera.translation() - poses[i].world_from_camera.translation()).norm(),
        1e-8);
  std::filesystem::remove(file);
  EXPECT_THROW(readTumTrajectory(file), std::runtime_error);
}

}  // namespace
}  // namespace semap::eval
