// Runs the SLAM system over an input from start to end: opens the source, resolves the
// calibration, rectifies each frame and feeds the system. Shared by `semap slam`,
// `semap bench slam` and the mapping pipeline.
#pragma once

#include <atomic>
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "core/calibration.h"
#include "slam/frame_source.h"
#include "slam/self_calibration.h"
#include "slam/slam_system.h"

namespace semap::slam {

struct SlamRunOptions {
  std::filesystem::path input;
  std::string calibration;  // preset, file, "self", or empty (see resolveCalibration)
  // Applied when the calibration is assumed (none given or found, or "self").
  SelfCalibrationOptions self_calibration;
  SlamOptions slam;
  int max_frames = 0;  // 0 = all
  // Set from another thread to stop reading: the frames read so far are finished normally.
  const std::atomic<bool>* stop = nullptr;  // not saved: a signal, not an option

  // Every field, for JSON (core/json_fields.h).
  template <class Self, class Visit>
  static void fields(Self& self, Visit&& visit) {
    visit("input", self.input);
    visit("calibration", self.calibration);
    visit("self_calibration", self.self_calibration);
    visit("slam", self.slam);
    visit("max_frames", self.max_frames);
  }
};

struct SlamRun {
  Calibration calibration;  // as given, self-calibrated or assumed (input camera)
  // Its estimate from the video, where the calibration was not given (found or not).
  std::optional<SelfCalibration> self_calibration;
  PinholeCamera camera;  // rectified camera SLAM ran with
  std::string source;    // description of the input
  int frames_read = 0;
  std::vector<std::string> frame_names;  // by frame index: InputFrame::name
  double seconds = 0;       // wall time, reading included, self-calibration not (it has its own)
  double read_seconds = 0;  // decoding and rectification alone
  std::vector<std::string> warnings;   // an input that ended early or broke mid-way
  std::unique_ptr<SlamSystem> system;  // finished
};

// `progress(frames_read, frames_total or -1)` after each frame. `source` (not owned) replaces
// the one options.input names (a live camera); the calibration is still resolved against
// options.input. Throws std::runtime_error or std::invalid_argument with the reason for bad
// inputs.
SlamRun runSlam(const SlamRunOptions& options, const std::function<void(int, int)>& progress = {},
                SlamListener* listener = nullptr, FrameSource* source = nullptr);

// A keyframe's semi-dense points that passed the filter, in its own frame.
struct KeyframePoint {
  int x, y;                  // its pixel
  Eigen::Vector3f position;  // keyframe frame, map units
  uint8_t r, g, b;
  float idepth_std;  // standard deviation of the inverse depth, relative to it
};

struct PointFilter {
  // Keep hypotheses whose inverse-depth standard deviation is below this share of it.
  float max_relative_std = 0.1f;
  int min_validity = 5;

  // Every field, for JSON (core/json_fields.h).
  template <class Self, class Visit>
  static void fields(Self& self, Visit&& visit) {
    visit("max_relative_std", self.max_relative_std);
    visit("min_validity", self.min_validity);
  }
};

std::vector<KeyframePoint> keyframePoints(const Keyframe& keyframe, const PointFilter& filter = {});

// The keyframe's smoothed inverse depth and its standard deviation per pixel (CV_32F, 0
// where there is no valid hypothesis), as fusion's occlusion test and the normals read them.
void inverseDepthImages(const Keyframe& keyframe, cv::Mat* inverse_depth, cv::Mat* sigma);

}  // namespace semap::slam
