// Loop closure in the keyframe graph on rendered keyframes with true depth: a path out and
// back whose odometry carries a systematic error; returning to the start, the optimiser
// finds the earlier keyframes, verifies the alignment both ways, adds loop edges, and the
// optimised keyframe trajectory is closer to the truth than the open chain. Round the room
// with a larger drift, only the feature-based starting guess closes the loop. The window
// bundle adjustment, which takes out most of such a drift, is off but where it is tested.
#include "slam/map_optimiser.h"

#include <gtest/gtest.h>

#include <cmath>
#include <iostream>

#include "eval/trajectory_error.h"
#include "slam_fixture.h"

namespace semap::slam {
namespace {

struct GraphRun {
  OptimiserStats stats;
  double ate_m = 0;
};

GraphRun runGraph(const std::vector<KeyframePtr>& keyframes, const std::vector<SE3>& truth,
                  bool loop_closure, int neighbour_edges = 0, bool feature_guess = true,
                  int bundle_window = 0) {
  MapOptimiserOptions options;
  options.loop_closure = loop_closure;
  options.neighbour_edges = neighbour_edges;
  options.loop_feature_guess = feature_guess;
  // Keep the injected odometry error unless asked: the edges are the tracker's poses as given.
  options.refine_odometry = false;
  options.bundle_window = bundle_window;
  MapOptimiser optimiser(options);
  for (const KeyframePtr& k : keyframes) optimiser.addKeyframe(k);
  std::vector<eval::TimedPose> estimate, ground_truth;
  for (const KeyframePose& p : optimiser.poses()) {
    estimate.push_back({static_cast<double>(p.id), p.world_from_keyframe.rigid()});
    ground_truth.push_back({static_cast<double>(p.id), truth[static_cast<size_t>(p.id)]});
  }
  eval::TrajectoryErrorOptions eval_options;
  eval_options.max_dt_s = 0.1;
  return {optimiser.stats(),
          eval::evaluateTrajectory(estimate, ground_truth, eval_options).ate_rmse_m};
}

// Keyframes at `frames` of `views` with true depth; the odometry between them errs by
// `yaw_error_rad` and is `length_factor` times the true step. With `scale_drift` keyframe i's
// map is in units of scale_drift^i metres and the odometry in its parent's units, as a
// tracker's is. `truth` receives the true poses
// relative to the first keyframe, as the map's world is.
std::vector<KeyframePtr> chain(const synthetic::SyntheticViews& views,
                               const std::vector<int>& frames, double yaw_error_rad,
                               std::vector<SE3>& truth, double length_factor = 1.05,
                               double scale_drift = 1.0) {
  const SE3 yaw_error(
      Eigen::Quaterniond(Eigen::AngleAxisd(yaw_error_rad, Eigen::Vector3d::UnitY())),
      Eigen::Vector3d::Zero());
  std::vector<KeyframePtr> keyframes;
  truth.clear();
  SE3 raw;
  for (size_t i = 0; i < frames.size(); ++i) {
    const synthetic::RenderedView view = views.view(frames[i]);
    auto k = std::make_shared<Keyframe>();
    k->id = static_cast<int>(i);
    k->frame = view.frame;
    auto depth = std::make_shared<DepthMap>(view.frame, DepthFilterOptions{});
    const double units = std::pow(scale_drift, static_cast<double>(i));  // map units per metre
    cv::Mat idepth = synthetic::SyntheticViews::inverseDepth(view.depth) / units;
    depth->initialiseFromIdepth(idepth, 1e-4f);
    depth->regularise();
    k->depth = std::make_shared<const FinalDepth>(*depth);
    if (i > 0) {
      const SE3 relative = truth.back().inverse() * view.world_from_camera;
      k->parent = k->id - 1;
      k->parent_from_keyframe =
          SE3(relative.rotation(), length_factor * units / scale_drift * relative.translation()) *
          yaw_error;
      raw = raw * k->parent_from_keyframe;
    }
    k->raw_world_from_keyframe = raw;
    k->reference = TrackingReference::fromDepthMap(*depth, k->id, raw);
    keyframes.push_back(k);
    truth.push_back(view.world_from_camera);
  }
  const SE3 first = truth.front().inverse();
  for (SE3& t : truth) t = first * t;
  return keyframes;
}

TEST(MapOptimiser, LoopClosureReducesDriftOnAnOutAndBackPath) {
  const int far = synthetic::kSanitized ? 40 : 100;  // the turning point (frames)
  const synthetic::SyntheticViews views(far + 1);
  std::vector<int> frames;
  for (int f = 0; f <= far; f += 10) frames.push_back(f);
  for (int f = far - 10; f >= 0; f -= 10) frames.push_back(f);
  std::vector<SE3> truth;
  const std::vector<KeyframePtr> keyframes = chain(views, frames, 0.007, truth);  // 0.4 degrees

  const GraphRun open = runGraph(keyframes, truth, false);
  const GraphRun closed = runGraph(keyframes, truth, true);
  std::cout << "out and back: " << closed.stats.loop_closures << " loop edges ("
            << closed.stats.loop_attempts << " tried), keyframe ATE " << open.ate_m << " m open, "
            << closed.ate_m << " m closed\n";
  EXPECT_EQ(open.stats.loop_closures, 0);
  EXPECT_GE(closed.stats.loop_closures, 1);
  EXPECT_GE(closed.stats.optimisations, 1);
  EXPECT_LT(closed.ate_m, 0.5 * open.ate_m);

  // Edges to the keyframes before the parent, verified the same way, also pull the chain in.
  const GraphRun neighbours = runGraph(keyframes, truth, false, 2);
  std::cout << "neighbour edges: " << neighbours.stats.neighbour_edges << ", keyframe ATE "
            << neighbours.ate_m << " m\n";
  EXPECT_GT(neighbours.stats.neighbour_edges, static_cast<int>(keyframes.size()) / 2);
  if (!synthetic::kSanitized) {  // the sanitized run's short path has too little drift
    EXPECT_LT(neighbours.ate_m, open.ate_m);
  }
}

// The path out and back with the scale drift of a monocular map: each keyframe's map 3 %
// larger than its parent's, the odometry exact in the parent's units. Chained, the keyframes'
// positions stretch along the path; placed by the window bundle adjustment against their
// four ancestors, each keyframe's scale is measured against the window's and the chain holds.
TEST(MapOptimiser, TheWindowBundleHoldsTheScaleOfADriftingChain) {
  const int far = synthetic::kSanitized ? 40 : 100;
  const synthetic::SyntheticViews views(far + 1);
  std::vector<int> frames;
  for (int f = 0; f <= far; f += 10) frames.push_back(f);
  for (int f = far - 10; f >= 0; f -= 10) frames.push_back(f);
  std::vector<SE3> truth;
  const std::vector<KeyframePtr> keyframes = chain(views, frames, 0, truth, 1.0, 1.03);
  const GraphRun odometry = runGraph(keyframes, truth, false);
  const GraphRun bundle =
      runGraph(keyframes, truth, /*loop_closure=*/false, 0, true, /*bundle_window=*/5);
  std::cout << "drifting scale: " << bundle.stats.bundle_adjustments << " keyframes placed by "
            << "the bundle; keyframe ATE " << odometry.ate_m << " m by odometry, " << bundle.ate_m
            << " m by the bundle\n";
  // All but the first two (the window needs two held keyframes).
  EXPECT_EQ(bundle.stats.bundle_adjustments, static_cast<int>(keyframes.size()) - 2);
  EXPECT_LT(bundle.ate_m, 0.25 * odometry.ate_m);
}

// Once round the room (20 keyframes) with 1.15 degrees of drift a step: back at the start the
// chained poses are 23 degrees off, beyond the direct alignment's basin (measured: it closes
// the loop with 0.6 degrees a step, not with 1.15); the ORB + PnP guess brings it in.
TEST(MapOptimiser, FeatureGuessClosesALoopWithDriftBeyondTheDirectAlignmentsReach) {
  const synthetic::SyntheticViews views(300, "loop");
  std::vector<int> frames;
  for (int f = 0; f < 300; f += 15) frames.push_back(f);
  frames.push_back(299);  // where it started
  std::vector<SE3> truth;
  const std::vector<KeyframePtr> keyframes = chain(views, frames, 0.02, truth);
  const GraphRun direct = runGraph(keyframes, truth, true, 0, /*feature_guess=*/false);
  const GraphRun guided = runGraph(keyframes, truth, true, 0, /*feature_guess=*/true);
  std::cout << "round the room: " << direct.stats.loop_closures << " loop edges from the "
            << "chained guess, " << guided.stats.loop_closures << " from features (of "
            << guided.stats.loop_attempts << " tried); keyframe ATE " << direct.ate_m << " m, "
            << guided.ate_m << " m\n";
  EXPECT_GT(guided.stats.loop_closures, direct.stats.loop_closures);
  EXPECT_LT(guided.ate_m, direct.ate_m);
}

}  // namespace
}  // namespace semap::slam
