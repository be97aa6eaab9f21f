// `semap bench slam INPUT`: frames per second of tracking alone (one thread: every frame
// aligned again against the keyframe the full run tracked it against, from the previous
// frame's pose) and of the whole SLAM system (three threads, reading and rectification
// included), as JSON; the whole system again without the window bundle adjustment, as the
// reference its cost is read against; the process's peak memory after the whole run, and the
// trajectory's error (Sim3-aligned ATE) where the input has a ground truth (--gt, or the
// groundtruth.txt of a sequence folder such as `semap synth` writes). docs/architecture.md
// §12's budgets at 640x480: tracking >= 60, whole >= 30.
#include <sys/resource.h>

#include <chrono>
#include <filesystem>
#include <iostream>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>

#include "app/command.h"
#include "app/slam_outputs.h"
#include "core/rectifier.h"
#include "eval/trajectory_error.h"
#include "slam/frame_source.h"
#include "slam/se3_tracker.h"
#include "slam/slam_runner.h"

namespace semap::app {
namespace {

using Clock = std::chrono::steady_clock;

struct SlamBenchOptions {  // not JSON: one command's flags
  slam::SlamRunOptions run;
  std::string ground_truth;  // TUM; empty: the input folder's groundtruth.txt, if any
};

// The process's peak resident memory so far, MB.
double peakMemoryMb() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return static_cast<double>(usage.ru_maxrss) / 1024.0;  // kilobytes on Linux
}

// {"ate_rmse_m", "ate_percent_of_path", "pairs", "ground_truth"}, or null without a truth.
nlohmann::json trajectoryError(const slam::SlamSystem& system, const SlamBenchOptions& o) {
  std::filesystem::path truth = o.ground_truth;
  if (truth.empty()) {
    truth = std::filesystem::path(o.run.input) / "groundtruth.txt";
    if (!std::filesystem::is_regular_file(truth)) return nullptr;
  }
  const eval::TrajectoryError e =
      eval::evaluateTrajectory(estimatedTrajectory(system), eval::readTumTrajectory(truth));
  return {{"ate_rmse_m", e.ate_rmse_m},
          {"ate_percent_of_path",
           e.ground_truth_length_m > 0 ? 100 * e.ate_rmse_m / e.ground_truth_length_m : 0.0},
          {"pairs", e.pairs},
          {"ground_truth", truth.string()}};
}

int benchSlam(const SlamBenchOptions& o) {
  const slam::SlamRun run = slam::runSlam(o.run);
  const double peak_memory_mb = peakMemoryMb();  // before the runs below add their own
  const slam::SlamSystem& system = *run.system;
  std::map<int, slam::ReferencePtr> references;
  for (const auto& [keyframe, pose] : system.keyframes())
    references[keyframe->id] = keyframe->reference;

  // Tracking alone, on one thread, over the same frames.
  std::unique_ptr<slam::FrameSource> source = slam::openFrameSource(o.run.input);
  const Rectifier rectifier(run.calibration.camera);
  const std::vector<slam::FrameRecord>& records = system.frames();
  double tracking_s = 0;
  int tracked = 0;
  SE3 previous_keyframe_from_frame;
  int previous_keyframe = -1;
  for (int i = 0; i < run.frames_read; ++i) {
    std::optional<slam::InputFrame> input = source->next();
    if (!input) break;
    if (static_cast<size_t>(i) >= records.size() || !records[static_cast<size_t>(i)].hasPose())
      continue;
    const slam::FrameRecord& r = records[static_cast<size_t>(i)];
    const auto reference = references.find(r.keyframe);
    if (reference == references.end()) continue;
    cv::Mat colour, grey;
    rectifier.rectify(input->image, colour, grey);
    const slam::Frame frame(i, input->timestamp, colour, grey, run.camera);
    const SE3 guess =
        previous_keyframe == r.keyframe ? previous_keyframe_from_frame : r.keyframe_from_frame;
    const Clock::time_point start = Clock::now();
    slam::trackSE3(*reference->second, frame, guess.inverse(), {}, o.run.slam.tracker);
    tracking_s += std::chrono::duration<double>(Clock::now() - start).count();
    ++tracked;
    previous_keyframe = r.keyframe;
    previous_keyframe_from_frame = r.keyframe_from_frame;
  }
  const slam::SlamStats stats = system.stats();
  slam::SlamRunOptions without_bundle = o.run;
  without_bundle.slam.optimiser.bundle_window = 0;
  const slam::SlamRun reference = slam::runSlam(without_bundle);
  auto fps = [](const slam::SlamRun& r) { return r.seconds > 0 ? r.frames_read / r.seconds : 0.0; };
  std::cout << nlohmann::json{
                   {"benchmark", "slam"},
                   {"input", run.source},
                   {"calibration", run.calibration.source},
                   {"width", run.camera.width},
                   {"height", run.camera.height},
                   {"frames", run.frames_read},
                   {"tracked", stats.frames_tracked},
                   {"keyframes", stats.keyframes},
                   {"tracking_only_fps", tracking_s > 0 ? tracked / tracking_s : 0.0},
                   {"tracking_only_ms", tracked > 0 ? 1000.0 * tracking_s / tracked : 0.0},
                   {"whole_slam_fps", fps(run)},
                   {"whole_slam_fps_without_bundle", fps(reference)},
                   {"read_ms_per_frame", run.frames_read > 0 ? 1000.0 * run.read_seconds / run.frames_read : 0.0},
                   {"tracking_thread_ms", stats.tracking.meanMs()},
                   {"mapping_thread_ms", stats.mapping.meanMs()},
                   {"graph_thread_ms", stats.graph.meanMs()},
                   {"peak_memory_mb", peak_memory_mb},
                   {"trajectory_error", trajectoryError(system, o)},
                   {"budgets", {{"tracking_only_fps", 60}, {"whole_slam_fps", 30}}},
               }
                   .dump(2)
            << std::endl;
  return kExitOk;
}

}  // namespace

Command addSlamBench(CLI::App& bench) {
  auto o = std::make_shared<SlamBenchOptions>();
  CLI::App* app =
      bench.add_subcommand("slam", "Frames per second of tracking alone and of the whole SLAM");
  addVersionFlag(*app);
  app->add_option("input", o->run.input, "Video file, image folder or TUM RGB-D folder")
      ->required();
  app->add_option("--calib", o->run.calibration, "Calibration file or preset (as `semap slam`)");
  app->add_option("--max-frames", o->run.max_frames, "Frames (0 = all)")
      ->check(CLI::NonNegativeNumber);
  app->add_option("--gt", o->ground_truth,
                  "Ground-truth trajectory (TUM) for the ATE; default: INPUT/groundtruth.txt")
      ->check(CLI::ExistingFile);
  return {"bench slam", app, [o] { return benchSlam(*o); }};
}

}  // namespace semap::app
