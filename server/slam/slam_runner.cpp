#include "slam/slam_runner.h"

#include <chrono>
#include <cmath>

#include "core/rectifier.h"
#include "slam/frame_source.h"
#include "slam/se3_tracker.h"

namespace semap::slam {
namespace {

// Replaces the assumed camera by the video's own estimate where it can be had: it reads the
// input's first frames once more, from a source of its own.
void selfCalibrateRun(const SlamRunOptions& options, bool live, SlamRun* run) {
  SelfCalibration estimate;
  if (live) {
    estimate.camera = run->calibration.camera;
    estimate.fov_deg = estimate.camera.horizontalFieldOfView();
    estimate.reason = "a live camera is not self-calibrated (its frames cannot be read twice)";
  } else {
    const std::unique_ptr<FrameSource> clip = openFrameSource(options.input);
    estimate = selfCalibrate(*clip, run->calibration.camera, options.self_calibration);
  }
  if (estimate.estimated) {
    run->calibration.camera = estimate.camera;
    run->calibration.source = "self-calibrated from the video: " + estimate.summary();
    run->calibration.assumed = false;
  } else {
    run->calibration.source += " (self-calibration failed: " + estimate.reason + ")";
  }
  run->self_calibration = std::move(estimate);
}

}  // namespace

SlamRun runSlam(const SlamRunOptions& options, const std::function<void(int, int)>& progress,
                SlamListener* listener, FrameSource* given_source) {
  using Clock = std::chrono::steady_clock;
  Clock::time_point start = Clock::now();
  SlamRun run;
  std::unique_ptr<FrameSource> opened;
  if (given_source == nullptr) opened = openFrameSource(options.input);
  FrameSource* source = given_source != nullptr ? given_source : opened.get();
  run.source = source->description();
  const cv::Size size = source->frameSize();
  run.calibration = resolveCalibration(options.calibration, options.input, size.width, size.height);
  if (run.calibration.assumed && options.self_calibration.enabled) {
    selfCalibrateRun(options, given_source != nullptr, &run);
    start = Clock::now();  // the estimate has its own seconds; the frame rate is SLAM's
  }
  if (listener != nullptr) listener->calibrated(run.calibration);
  const Rectifier rectifier(run.calibration.camera);
  run.camera = rectifier.outputCamera();
  run.system = std::make_unique<SlamSystem>(run.camera, options.slam, listener);
  int total = source->frameCount();  // -1 when unknown
  if (options.max_frames > 0)
    total = total < 0 ? options.max_frames : std::min(total, options.max_frames);
  double read_seconds = 0;
  // Level 0's gradients only where the tracker aligns there; keyframes get theirs anyway.
  const bool finest_gradients = finestTrackingLevel(options.slam.tracker, run.camera.width) == 0;
  while (options.max_frames <= 0 || run.frames_read < options.max_frames) {
    if (options.stop != nullptr && options.stop->load()) {
      run.warnings.push_back("stopped after " + std::to_string(run.frames_read) +
                             " frames; the map covers the frames read");
      break;
    }
    const Clock::time_point read_start = Clock::now();
    std::optional<InputFrame> input;
    try {
      input = source->next();
    } catch (const std::exception& e) {
      // A source that breaks mid-way still leaves the map of what came before.
      if (run.frames_read == 0) throw;
      run.warnings.push_back("the input failed after " + std::to_string(run.frames_read) +
                             " frames (" + e.what() + "); the map covers the frames before");
      break;
    }
    if (!input) break;
    cv::Mat colour, grey;
    rectifier.rectify(input->image, colour, grey);
    auto frame = std::make_shared<const Frame>(input->index, input->timestamp, std::move(colour),
                                               grey, run.camera, input->name, finest_gradients);
    read_seconds += std::chrono::duration<double>(Clock::now() - read_start).count();
    run.frame_names.push_back(input->name);
    run.system->addFrame(std::move(frame));
    ++run.frames_read;
    if (progress) progress(run.frames_read, total);
  }
  if (total > 0 && run.frames_read < total && run.warnings.empty())
    run.warnings.push_back("the input ended after " + std::to_string(run.frames_read) + " of " +
                           std::to_string(total) +
                           " frames (truncated or damaged); the map covers the frames read");
  run.system->finish();
  run.read_seconds = read_seconds;
  run.seconds = std::chrono::duration<double>(Clock::now() - start).count();
  return run;
}

std::vector<KeyframePoint> keyframePoints(const Keyframe& keyframe, const PointFilter& filter) {
  std::vector<KeyframePoint> points;
  const PinholeCamera& camera = keyframe.frame->camera();
  const cv::Mat& colour = keyframe.frame->colour;
  for (const FinalDepthPoint& p : keyframe.depth->points()) {
    if (p.validity < filter.min_validity || !(p.idepth > 0)) continue;
    const float relative_std = std::sqrt(p.variance_smoothed) / p.idepth;
    if (relative_std > filter.max_relative_std) continue;
    const cv::Vec3b bgr = colour.at<cv::Vec3b>(p.y, p.x);
    points.push_back({p.x, p.y, camera.unproject(p.x, p.y, 1.0 / p.idepth).cast<float>(), bgr[2],
                      bgr[1], bgr[0], relative_std});
  }
  return points;
}

void inverseDepthImages(const Keyframe& keyframe, cv::Mat* inverse_depth, cv::Mat* sigma) {
  const FinalDepth& depth = *keyframe.depth;
  *inverse_depth = cv::Mat(depth.height(), depth.width(), CV_32F, cv::Scalar(0));
  *sigma = cv::Mat(depth.height(), depth.width(), CV_32F, cv::Scalar(0));
  for (const FinalDepthPoint& p : depth.points()) {
    if (!(p.idepth > 0)) continue;
    inverse_depth->at<float>(p.y, p.x) = p.idepth;
    sigma->at<float>(p.y, p.x) = std::sqrt(p.variance_smoothed);
  }
}

}  // namespace semap::slam
