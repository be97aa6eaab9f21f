// The whole SLAM system on rendered sequences with ground truth: every frame tracked, the
// trajectory error after Sim3 alignment, determinism, waiting through pure rotation, loop
// closure round the room, relocalisation, live dropping, the outdoor driving scene.
#include "slam/slam_system.h"

#include <gtest/gtest.h>

#include <iostream>
#include <numbers>
#include <optional>

#include "eval/trajectory_error.h"
#include "slam_fixture.h"

namespace semap::slam {
namespace {

struct RunResult {
  std::vector<FrameRecord> frames;
  std::vector<std::pair<double, Sim3>> trajectory;
  SlamStats stats;
  eval::TrajectoryError error;
  std::vector<std::optional<TrackingState>> live_states;  // as first reported while running
  std::vector<std::pair<KeyframePtr, KeyframePose>> keyframes;
};

class StateRecorder : public SlamListener {
 public:
  // The first report of each frame: frames held by the initialiser are reported again
  // once they are tracked.
  void frameTracked(const FrameRecord& r) override {
    const auto i = static_cast<size_t>(r.index);
    if (states.size() <= i) states.resize(i + 1);
    if (!states[i]) states[i] = r.state;
  }
  std::vector<std::optional<TrackingState>> states;
};

// The run's trajectory error (Sim3-aligned) against the true poses.
void score(RunResult& r, const std::vector<eval::TimedPose>& truth) {
  std::vector<eval::TimedPose> estimate;
  for (const auto& [t, pose] : r.trajectory) estimate.push_back({t, pose.rigid()});
  if (estimate.size() >= 3) r.error = eval::evaluateTrajectory(estimate, truth);
}

RunResult run(const synthetic::SyntheticViews& views, int frames, const SlamOptions& options = {}) {
  StateRecorder recorder;
  SlamSystem slam(views.camera(), options, &recorder);
  for (int i = 0; i < frames; ++i) slam.addFrame(views.view(i).frame);
  slam.finish();
  RunResult r{slam.frames(),   slam.trajectory(), slam.stats(), {},
              recorder.states, slam.keyframes()};
  std::vector<eval::TimedPose> truth;
  for (int i = 0; i < frames; ++i)
    truth.push_back({i / 30.0, views.poses()[static_cast<size_t>(i)]});
  score(r, truth);
  return r;
}

double atePercent(const RunResult& r) {
  return 100.0 * r.error.ate_rmse_m / r.error.ground_truth_length_m;
}

int framesWithPose(const RunResult& r) {
  int n = 0;
  for (const FrameRecord& f : r.frames) n += f.hasPose() ? 1 : 0;
  return n;
}

TEST(SlamSystem, HandheldIndoorTracksEveryFrame) {
  const int frames = synthetic::sequenceLength(300);
  const synthetic::SyntheticViews views(frames, "handheld", "indoor", synthetic::kSanitized);
  const RunResult r = run(views, frames);
  std::cout << "handheld indoor: " << framesWithPose(r) << "/" << frames << " frames, "
            << r.stats.keyframes << " keyframes, ATE " << r.error.ate_rmse_m
            << " m = " << atePercent(r) << " % of " << r.error.ground_truth_length_m << " m\n";
  EXPECT_EQ(framesWithPose(r), frames);
  EXPECT_EQ(r.stats.frames_lost, 0);
  // DESIGN's target (0.83 % reached with the window bundle adjustment; 1.04 % without).
  if (!synthetic::kSanitized) {
    EXPECT_LT(atePercent(r), 1.0);
  }
}

// Keyframe ATE (metres, Sim3-aligned) of the chained tracking poses or the optimised ones.
double keyframeAte(const RunResult& r, const synthetic::SyntheticViews& views, bool optimised) {
  std::vector<eval::TimedPose> estimate, truth;
  for (const auto& [keyframe, pose] : r.keyframes) {
    const double t = keyframe->frame->timestamp;
    estimate.push_back(
        {t, optimised ? pose.world_from_keyframe.rigid() : keyframe->raw_world_from_keyframe});
    truth.push_back({t, views.poses()[static_cast<size_t>(keyframe->frame->index)]});
  }
  return eval::evaluateTrajectory(estimate, truth).ate_rmse_m;
}

TEST(SlamSystem, LoopRoundTheRoomClosesAndLowersTheError) {
  // One circle of 300 frames (under the sanitizers its first 40, which close nothing).
  const int frames = synthetic::sequenceLength(300);
  const synthetic::SyntheticViews views(300, "loop", "indoor", synthetic::kSanitized);
  const RunResult r = run(views, frames);
  EXPECT_EQ(framesWithPose(r), frames);
  EXPECT_EQ(r.stats.frames_lost, 0);
  if (synthetic::kSanitized) return;
  const double chained = keyframeAte(r, views, false), optimised = keyframeAte(r, views, true);
  std::cout << "loop: " << r.stats.optimiser.loop_closures << " loop edges ("
            << r.stats.optimiser.loop_attempts << " tried), keyframe ATE " << chained
            << " m chained, " << optimised << " m optimised; frames " << atePercent(r) << " % of "
            << r.error.ground_truth_length_m << " m\n";
  EXPECT_GE(r.stats.optimiser.loop_closures, 1);
  EXPECT_LT(optimised, chained);
  EXPECT_LT(atePercent(r), 1.0);
}

TEST(SlamSystem, SameInputGivesTheSameTrajectory) {
  const int frames = synthetic::sequenceLength(60);
  const synthetic::SyntheticViews views(frames, "handheld", "indoor", synthetic::kSanitized);
  const RunResult a = run(views, frames), b = run(views, frames);
  ASSERT_EQ(a.trajectory.size(), b.trajectory.size());
  ASSERT_GT(a.trajectory.size(), static_cast<size_t>(frames / 2));
  for (size_t i = 0; i < a.trajectory.size(); ++i) {
    EXPECT_EQ(a.trajectory[i].first, b.trajectory[i].first);
    EXPECT_EQ(a.trajectory[i].second.matrix(), b.trajectory[i].second.matrix()) << "pose " << i;
  }
}

TEST(SlamSystem, PureRotationStartWaitsForTranslation) {
  const int frames = synthetic::sequenceLength(150);
  const int rotating = frames / 5;  // the first 20 % only rotate
  const synthetic::SyntheticViews views(frames, "rotation_start", "indoor", synthetic::kSanitized);
  const RunResult r = run(views, frames);
  // While only rotating, the live status says so instead of guessing depth.
  int waiting = 0;
  for (int i = 1; i < rotating; ++i)
    waiting += r.live_states[static_cast<size_t>(i)] == TrackingState::kWaitingForTranslation;
  EXPECT_GE(waiting, (rotating - 1) * 4 / 5);
  if (synthetic::kSanitized) return;
  // Then it tracks, and no pose it writes is garbage: each is close to the truth.
  EXPECT_GE(framesWithPose(r), frames - 40);
  EXPECT_EQ(r.stats.frames_lost, 0);
  std::cout << "rotation start: " << framesWithPose(r) << "/" << frames << " frames, ATE "
            << atePercent(r) << " %\n";
  EXPECT_LT(atePercent(r), 5.0);
}

TEST(SlamSystem, RelocalisesAfterGarbageFramesAndWritesNoPoseForThem) {
  const int before = synthetic::kSanitized ? 24 : 70, noise_frames = synthetic::kSanitized ? 4 : 10;
  const synthetic::SyntheticViews views(before + 20, "handheld", "indoor", synthetic::kSanitized);
  SlamOptions options;
  options.collapse_frames = 10;  // a loss this late is not a collapsed young map
  SlamSystem slam(views.camera(), options);
  int index = 0;
  for (int i = 0; i < before; ++i) slam.addFrame(views.view(i).withIndex(index++));
  // Frames of noise (a covered lens, a cut in the video), then the scene again.
  cv::RNG rng(5);
  for (int i = 0; i < noise_frames; ++i)
    slam.addFrame(synthetic::SyntheticViews::noiseFrame(rng, index++, views.camera()));
  const int after = synthetic::kSanitized ? 8 : 20;
  for (int i = before - 4; i < before + after; ++i) slam.addFrame(views.view(i).withIndex(index++));
  slam.finish();
  const std::vector<FrameRecord>& frames = slam.frames();
  const int resumed = before + noise_frames;
  for (int i = before; i < resumed; ++i)
    EXPECT_FALSE(frames[static_cast<size_t>(i)].hasPose()) << "noise frame " << i;
  int relocalised = 0, tracked_after = 0;
  for (int i = resumed; i < index; ++i) {
    relocalised += frames[static_cast<size_t>(i)].state == TrackingState::kRelocalised;
    tracked_after += frames[static_cast<size_t>(i)].hasPose();
  }
  EXPECT_EQ(relocalised, 1);
  EXPECT_GE(tracked_after, index - resumed - 2);
  EXPECT_EQ(slam.stats().relocalisations, 1);
}

// A fast pan through a few frames of noise (the camera kept moving while it saw nothing):
// where the camera is when the scene comes back is far from its last pose, and near where
// its last motion, kept up, takes it. The feature search is off, so only that guess can
// find it; from the last pose alone the rest of the video was lost.
TEST(SlamSystem, RelocalisesWhereTheLastMotionLeadsAfterAGapInAFastPan) {
  const int before = synthetic::kSanitized ? 24 : 60, noise_frames = 6;
  const int after = synthetic::kSanitized ? 8 : 20, frames = before + noise_frames + after;
  const synthetic::SyntheticViews views(frames, "fast", "indoor", synthetic::kSanitized);
  SlamOptions options;
  options.collapse_frames = 10;  // a loss this late is not a collapsed young map
  options.relocalisation_feature_keyframes = 0;
  SlamSystem slam(views.camera(), options);
  cv::RNG rng(5);
  for (int i = 0; i < frames; ++i) {
    const bool seen = i < before || i >= before + noise_frames;
    slam.addFrame(seen ? views.view(i).frame
                       : synthetic::SyntheticViews::noiseFrame(rng, i, views.camera()));
  }
  slam.finish();
  const std::vector<FrameRecord>& records = slam.frames();
  int tracked_before = 0, tracked_after = 0;
  for (int i = 0; i < before; ++i) tracked_before += records[static_cast<size_t>(i)].hasPose();
  for (int i = before + noise_frames; i < frames; ++i)
    tracked_after += records[static_cast<size_t>(i)].hasPose();
  ASSERT_EQ(tracked_before, before) << "the pan must be tracked up to the gap";
  EXPECT_GE(tracked_after, after - 1);
  EXPECT_EQ(slam.stats().relocalisations, 1);
}

// Kidnapped: after a stretch of the handheld sequence the video cuts back to near its start
// (views 5 cm beside those of the first frames, never seen as such). The last pose and the
// recent keyframes say nothing there; ORB + PnP against the whole map finds it. Without the
// feature search the rest of the video is lost. Cut instead to the far side of the room,
// which the map has never seen, nothing may be placed.
TEST(SlamSystem, RelocalisesByFeaturesWhereTheVideoCutsToAnEarlierPlaceAndNowhereElse) {
  const int before = synthetic::kSanitized ? 40 : 150, after = synthetic::kSanitized ? 6 : 15;
  const int back_to = synthetic::kSanitized ? 4 : 15;
  const synthetic::SyntheticViews views(before, "handheld", "indoor", synthetic::kSanitized);
  std::vector<synthetic::RenderedView> mapped, earlier, unseen;
  for (int i = 0; i < before; ++i) mapped.push_back(views.view(i));
  const SE3 beside(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0.05, 0.02, 0));
  auto axis = [](const SE3& world_from_camera) {
    return world_from_camera.rotation() * Eigen::Vector3d::UnitZ();
  };
  // The unseen side: level, looking against the mapped views' mean direction.
  Eigen::Vector3d mean_axis = Eigen::Vector3d::Zero();
  for (const synthetic::RenderedView& m : mapped) mean_axis += axis(m.world_from_camera);
  const Eigen::Vector3d up = Eigen::Vector3d::UnitZ();  // world z is up
  const Eigen::Vector3d z = -(mean_axis - mean_axis.dot(up) * up).normalized();
  const Eigen::Vector3d y = -up, x = y.cross(z);  // camera y points down
  Eigen::Matrix3d away;
  away << x, y, z;
  for (int i = 0; i < after; ++i) {
    const SE3& pose = views.poses()[static_cast<size_t>(back_to + i)];
    earlier.push_back(views.viewAt(pose * beside, before + i));
    const SE3 turned(Eigen::Quaterniond(away), pose.translation());
    // More than 80 degrees from every mapped view: with a 63-degree field of view (76 on
    // the diagonal) the two look in no common direction.
    for (const synthetic::RenderedView& m : mapped)
      ASSERT_LT(axis(turned).dot(axis(m.world_from_camera)), std::cos(80 * std::numbers::pi / 180))
          << "the far side was seen";
    unseen.push_back(views.viewAt(turned, before + i));
  }

  auto runWith = [&](int feature_keyframes, const std::vector<synthetic::RenderedView>& cut) {
    SlamOptions options;
    options.relocalisation_candidates = 1;  // the current keyframe only, from the last pose
    options.collapse_frames = 10;           // a loss this late is not a collapsed young map
    options.relocalisation_feature_keyframes = feature_keyframes;
    SlamSystem slam(views.camera(), options);
    std::vector<synthetic::RenderedView> input = mapped;
    input.insert(input.end(), cut.begin(), cut.end());
    for (const synthetic::RenderedView& v : input) slam.addFrame(v.frame);
    slam.finish();
    RunResult r{slam.frames(), slam.trajectory(), slam.stats(), {}, {}, {}};
    std::vector<eval::TimedPose> truth;
    for (const synthetic::RenderedView& v : input)
      truth.push_back({v.frame->timestamp, v.world_from_camera});
    score(r, truth);
    return r;
  };
  auto trackedAfterTheCut = [&](const RunResult& r) {
    int n = 0;
    for (int i = before; i < before + after; ++i) n += r.frames[static_cast<size_t>(i)].hasPose();
    return n;
  };

  const int features = SlamOptions{}.relocalisation_feature_keyframes;
  const RunResult without = runWith(0, earlier);
  // (The sanitized run's 40 frames end near the start, where the last pose still helps.)
  if (!synthetic::kSanitized) {
    EXPECT_EQ(trackedAfterTheCut(without), 0);
  }
  const RunResult with = runWith(features, earlier);
  const RunResult elsewhere = runWith(features, unseen);
  std::cout << "after the cut: " << trackedAfterTheCut(with) << "/" << after << " frames ("
            << trackedAfterTheCut(without) << " without the feature search), "
            << with.stats.relocalisations << " relocalisation(s), ATE " << with.error.ate_rmse_m
            << " m; cut to the unseen side: " << trackedAfterTheCut(elsewhere) << " placed\n";
  EXPECT_GE(with.stats.relocalisations, 1);
  EXPECT_GE(trackedAfterTheCut(with), after - 3);
  // The frames after the cut are placed where they are: the whole trajectory, cut included,
  // within 2 cm (RMSE after Sim3 alignment; the handheld sequence alone: about 1 cm).
  if (!synthetic::kSanitized) {
    EXPECT_LT(with.error.ate_rmse_m, 0.02);
  }
  EXPECT_EQ(trackedAfterTheCut(elsewhere), 0);
  EXPECT_EQ(elsewhere.stats.relocalisations, 0);
}

TEST(SlamSystem, LiveSourceDropsAndCountsWhenBehind) {
  const synthetic::SyntheticViews views(12, "handheld", "indoor", synthetic::kSanitized);
  SlamOptions options;
  options.live = true;
  options.queue_capacity = 1;
  SlamSystem slam(views.camera(), options);
  const std::vector<synthetic::RenderedView> rendered = [&] {
    std::vector<synthetic::RenderedView> v;
    for (int i = 0; i < 12; ++i) v.push_back(views.view(i));
    return v;
  }();
  for (int i = 0; i < 240; ++i)  // far faster than the tracker
    slam.addFrame(rendered[static_cast<size_t>(i % 12)].withIndex(i));
  slam.finish();
  const SlamStats stats = slam.stats();
  EXPECT_EQ(stats.frames_in, 240);
  EXPECT_GT(stats.frames_dropped, 0);
}

// A source that drops frames unevenly (a live camera on a loaded machine): the tracker's
// motion guess follows the timestamps, so a step over three frames is guessed three times
// as long as one over a single frame. Guessed as one frame's, the map collapsed and was
// thrown away on this clip (a reset, a third of the poses lost).
TEST(SlamSystem, FramesDroppedUnevenlyAreTrackedByTheirTimestamps) {
  const int frames = synthetic::sequenceLength(150);
  const synthetic::SyntheticViews views(frames, "handheld", "indoor", synthetic::kSanitized);
  StateRecorder recorder;
  SlamSystem slam(views.camera(), {}, &recorder);
  std::vector<eval::TimedPose> truth;
  uint32_t state = 12345;  // a fixed pattern: about three of ten frames after the first twelve
  for (int i = 0, sent = 0; i < frames; ++i) {
    state = state * 1664525u + 1013904223u;
    if (i >= 12 && (state >> 16) % 10 >= 3) continue;
    auto frame = std::make_shared<Frame>(*views.view(i).frame);
    frame->index = sent++;  // consecutive, as a live source numbers what reaches the tracker
    slam.addFrame(frame);
    truth.push_back({frame->timestamp, views.poses()[static_cast<size_t>(i)]});
  }
  slam.finish();
  RunResult r{slam.frames(), slam.trajectory(), slam.stats(), {}, recorder.states, {}};
  score(r, truth);
  std::cout << "dropped unevenly: " << framesWithPose(r) << "/" << truth.size() << " frames, "
            << r.stats.resets << " resets, ATE " << atePercent(r) << " %\n";
  EXPECT_EQ(r.stats.resets, 0);
  EXPECT_EQ(framesWithPose(r), static_cast<int>(truth.size()));
}

// Live, the frames the initialiser held are not tracked again while newer frames wait (the
// tracker would fall further behind), but for the newest, from the initialiser's pose of it.
// Here the whole clip is queued at once (deep enough to drop nothing), so frames always
// wait. Those left out have no pose; the map holds from there on.
TEST(SlamSystem, LiveInitialisationLeavesOutItsOlderFramesWhileNewerOnesWait) {
  const int frames = synthetic::sequenceLength(30);
  const synthetic::SyntheticViews views(frames, "handheld", "indoor", synthetic::kSanitized);
  std::vector<FramePtr> clip;
  for (int i = 0; i < frames; ++i) clip.push_back(views.view(i).frame);
  const auto run = [&](bool live) {
    SlamOptions options;
    options.live = live;
    options.live_queue = frames;
    SlamSystem slam(views.camera(), options);
    for (const FramePtr& frame : clip) slam.addFrame(frame);
    slam.finish();
    EXPECT_EQ(slam.stats().frames_dropped, 0);
    EXPECT_EQ(slam.stats().resets, 0) << (live ? "live" : "file");
    EXPECT_EQ(slam.stats().frames_lost, 0) << (live ? "live" : "file");
    return slam.frames();
  };
  const std::vector<FrameRecord> file = run(false), live = run(true);
  int left_out = 0, last_left_out = 0;
  for (int i = 0; i < frames; ++i) {
    EXPECT_TRUE(file[static_cast<size_t>(i)].hasPose()) << "file source, frame " << i;
    if (!live[static_cast<size_t>(i)].hasPose()) {
      ++left_out;
      last_left_out = i;
    }
  }
  EXPECT_GT(left_out, 1) << "the initialiser held ten frames or so";
  EXPECT_LE(left_out, frames / 3) << "the initialiser held ten frames or so";
  for (int i = last_left_out + 1; i < frames; ++i)
    EXPECT_TRUE(live[static_cast<size_t>(i)].hasPose()) << "live source, frame " << i;
}

TEST(SlamSystem, OutdoorDrivingTracks) {
  const int frames = synthetic::sequenceLength(200);
  const synthetic::SyntheticViews views(frames, "driving", "outdoor", synthetic::kSanitized);
  const RunResult r = run(views, frames);
  std::cout << "driving: " << framesWithPose(r) << "/" << frames << " frames, ATE " << atePercent(r)
            << " % of " << r.error.ground_truth_length_m << " m\n";
  EXPECT_GE(framesWithPose(r), frames * 9 / 10);
  if (!synthetic::kSanitized) {
    EXPECT_LT(atePercent(r), 2.0);
  }
}

}  // namespace
}  // namespace semap::slam
