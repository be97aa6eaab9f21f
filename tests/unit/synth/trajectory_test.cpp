// Trajectories: the loop closes, the rotation start does not translate, speeds scale, and
// bad requests are refused.
#include "synth/trajectory.h"

#include <gtest/gtest.h>

namespace semap::synth {
namespace {

double pathLength(const std::vector<SE3>& poses, size_t begin = 0, size_t end = SIZE_MAX) {
  double length = 0;
  for (size_t i = begin + 1; i < std::min(end, poses.size()); ++i)
    length += (poses[i].translation() - poses[i - 1].translation()).norm();
  return length;
}

TEST(Trajectory, LoopEndsWhereItStarts) {
  const Scene scene = indoorRoom(1);
  const auto poses = makeTrajectory(scene, "loop", 300, 1);
  EXPECT_LT((poses.front().translation() - poses.back().translation()).norm(), 1e-9);
  EXPECT_LT(rotationAngle(poses.front().rotation().conjugate() * poses.back().rotation()), 1e-9);
  EXPECT_GT(pathLength(poses), 4.0);  // a real circle, not a wiggle
}

TEST(Trajectory, RotationStartHasNoTranslationThenMoves) {
  const auto poses = makeTrajectory(indoorRoom(1), "rotation_start", 300, 1);
  EXPECT_LT(pathLength(poses, 0, 60), 1e-12);
  EXPECT_GT(rotationAngle(poses[0].rotation().conjugate() * poses[59].rotation()), 0.05);
  EXPECT_GT(pathLength(poses, 60, 300), 1.0);
}

TEST(Trajectory, FastIsThreeTimesHandheld) {
  const Scene scene = indoorRoom(1);
  const double slow = pathLength(makeTrajectory(scene, "handheld", 100, 1));
  const double fast = pathLength(makeTrajectory(scene, "fast", 100, 1));
  EXPECT_NEAR(fast / slow, 3.0, 0.3);
}

TEST(Trajectory, CameraLooksWhereLookAtSays) {
  const SE3 pose = lookAt({1, 2, 1.5}, {4, 2, 1.5});
  EXPECT_LT((pose * Eigen::Vector3d(0, 0, 3) - Eigen::Vector3d(4, 2, 1.5)).norm(), 1e-12);
  EXPECT_LT((pose.rotation() * Eigen::Vector3d(0, 1, 0) - Eigen::Vector3d(0, 0, -1)).norm(), 1e-12);
}

TEST(Trajectory, RefusesBadRequests) {
  EXPECT_THROW(makeTrajectory(indoorRoom(1), "driving", 10, 1), std::invalid_argument);
  EXPECT_THROW(makeTrajectory(indoorRoom(1), "teleport", 10, 1), std::invalid_argument);
  EXPECT_THROW(makeTrajectory(indoorRoom(1), "handheld", 0, 1), std::invalid_argument);
  EXPECT_THROW(sceneByName("moon", 1), std::invalid_argument);
  EXPECT_EQ(makeTrajectory(outdoorStreet(1), "driving", 10, 1).size(), 10u);
}

}  // namespace
}  // namespace semap::synth
