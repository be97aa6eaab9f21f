// The Sim3 pose graph: a drifted chain of keyframes (rotation, translation and scale drift)
// with one loop edge to the truth is pulled back; a consistent graph stays where it is.
#include "slam/pose_graph.h"

#include <gtest/gtest.h>

#include <random>

namespace semap::slam {
namespace {

TEST(PoseGraph, LoopEdgeRemovesDrift) {
  // The truth: ten keyframes on a circle looking outwards.
  std::map<int, Sim3> truth, drifted;
  const int n = 10;
  for (int i = 0; i < n; ++i) {
    const double a = 2 * M_PI * i / n;
    truth[i] = Sim3(Eigen::Quaterniond(Eigen::AngleAxisd(a, Eigen::Vector3d::UnitY())),
                    Eigen::Vector3d(std::cos(a), 0, std::sin(a)), 1.0);
  }
  // Odometry measured with a small systematic error per step (scale drift included).
  const Sim3 step_error = Sim3::exp((Vector7d() << 0.01, 0, 0.005, 0, 0.01, 0, 0.02).finished());
  std::vector<PoseGraphEdge> edges;
  drifted[0] = truth[0];
  for (int i = 1; i < n; ++i) {
    const Sim3 measured = truth[i - 1].inverse() * truth[i] * step_error;
    edges.push_back({i - 1, i, measured});
    drifted[i] = drifted[i - 1] * measured;
  }
  auto error = [&](const std::map<int, Sim3>& poses) {
    double sum = 0;
    for (int i = 0; i < n; ++i) sum += (poses.at(i).translation() - truth[i].translation()).norm();
    return sum / n;
  };
  const double before = error(drifted);
  edges.push_back({0, n - 1, truth[0].inverse() * truth[n - 1]});  // the loop, exact
  std::map<int, Sim3> optimised = drifted;
  const PoseGraphSummary summary = optimisePoseGraph(optimised, edges, 0, 100);
  const double after = error(optimised);
  EXPECT_LT(summary.final_cost, summary.initial_cost);
  EXPECT_LT(after, 0.3 * before) << "before " << before << " after " << after;
  EXPECT_EQ(optimised.at(0).matrix(), truth[0].matrix());  // the gauge stays put
}

TEST(PoseGraph, ConsistentGraphIsAFixedPoint) {
  std::map<int, Sim3> poses;
  std::vector<PoseGraphEdge> edges;
  std::mt19937 rng(3);
  std::normal_distribution<double> noise(0, 0.3);
  for (int i = 0; i < 6; ++i) {
    Vector7d x;
    for (int k = 0; k < 7; ++k) x[k] = noise(rng);
    poses[i] = Sim3::exp(x);
  }
  for (int i = 1; i < 6; ++i) edges.push_back({i - 1, i, poses[i - 1].inverse() * poses[i]});
  edges.push_back({0, 5, poses[0].inverse() * poses[5]});
  std::map<int, Sim3> optimised = poses;
  optimisePoseGraph(optimised, edges, 0, 50);
  for (int i = 0; i < 6; ++i)
    EXPECT_LT((optimised[i].matrix() - poses[i].matrix()).norm(), 1e-6) << "keyframe " << i;
}

}  // namespace
}  // namespace semap::slam
