// Rendered frames with exact depth and poses for the SLAM unit tests: the synthetic indoor
// room seen along a handheld trajectory, at 640x480.
#pragma once

#include <algorithm>
#include <memory>
#include <numbers>
#include <opencv2/imgproc.hpp>
#include <vector>

#include "slam/frame.h"
#include "slam/keyframe.h"
#include "support/sanitizers.h"
#include "synth/renderer.h"
#include "synth/scene.h"
#include "synth/trajectory.h"

namespace semap::slam::synthetic {

// Sanitized builds run the code (the ray caster most) 20-30 times slower: there the
// whole-sequence tests keep their checks for memory and undefined behaviour but on a
// shorter stretch of half-size frames rendered without supersampling, and leave accuracy
// bounds to the release build.
using test::kSanitized;
inline int sequenceLength(int frames) { return kSanitized ? std::min(frames, 40) : frames; }

struct RenderedView {
  FramePtr frame;
  SE3 world_from_camera;
  cv::Mat depth;  // CV_32F metres

  // The same image as input frame `index` (shares the pixels).
  FramePtr withIndex(int index) const {
    auto copy = std::make_shared<Frame>(*frame);
    copy->index = index;
    copy->timestamp = index / 30.0;
    return copy;
  }
};

class SyntheticViews {
 public:
  // `reduced`: 320x240 without supersampling (what sanitized whole-sequence runs use).
  explicit SyntheticViews(int frames, const std::string& trajectory = "handheld",
                          const std::string& scene = "indoor", bool reduced = false)
      : scene_(synth::sceneByName(scene, 1)),
        poses_(synth::makeTrajectory(scene_, trajectory, frames, 1)) {
    camera_ = reduced ? PinholeCamera::fromFieldOfView(320, 240, 62.7)
                      : PinholeCamera::fromFieldOfView(640, 480, 62.7);
    render_.supersampling = reduced ? 1 : 2;
  }

  const PinholeCamera& camera() const { return camera_; }
  const std::vector<SE3>& poses() const { return poses_; }

  RenderedView view(int i) const { return viewAt(poses_[static_cast<size_t>(i)], i); }
  // The scene from any pose, as input frame `index`.
  RenderedView viewAt(const SE3& world_from_camera, int index) const {
    const synth::RenderedFrame r = synth::render(scene_, camera_, world_from_camera, render_);
    return {frameFrom(r.rgb, index, camera_), world_from_camera, r.depth};
  }

  static FramePtr frameFrom(const cv::Mat& bgr, int index, const PinholeCamera& camera) {
    cv::Mat grey8, grey;
    cv::cvtColor(bgr, grey8, cv::COLOR_BGR2GRAY);
    grey8.convertTo(grey, CV_32F);
    return std::make_shared<const Frame>(index, index / 30.0, bgr, grey, camera);
  }

  // A frame of uniform noise (a covered lens, a cut in the video) as input frame `index`.
  static FramePtr noiseFrame(cv::RNG& rng, int index, const PinholeCamera& camera) {
    cv::Mat noise(camera.height, camera.width, CV_8UC3);
    rng.fill(noise, cv::RNG::UNIFORM, 0, 255);
    return frameFrom(noise, index, camera);
  }

  static cv::Mat inverseDepth(const cv::Mat& depth) {
    cv::Mat idepth(depth.size(), CV_32F, cv::Scalar(0));
    for (int y = 0; y < depth.rows; ++y)
      for (int x = 0; x < depth.cols; ++x) {
        const float z = depth.at<float>(y, x);
        if (z > 0) idepth.at<float>(y, x) = 1.0f / z;
      }
    return idepth;
  }

 private:
  synth::Scene scene_;
  std::vector<SE3> poses_;
  PinholeCamera camera_;
  synth::RenderOptions render_;
};

inline double degrees(double radians) { return radians * 180.0 / std::numbers::pi; }

// A keyframe of rendered view `i` with its true depth, in map lengths of `units_per_metre`
// times metres (as after scale drift).
inline KeyframePtr keyframeOf(const SyntheticViews& views, int i, float units_per_metre) {
  const RenderedView view = views.view(i);
  auto k = std::make_shared<Keyframe>();
  k->id = i;
  k->frame = view.frame;
  auto depth = std::make_shared<DepthMap>(view.frame, DepthFilterOptions{});
  cv::Mat idepth = SyntheticViews::inverseDepth(view.depth) / units_per_metre;
  depth->initialiseFromIdepth(idepth, 1e-4f);
  depth->regularise();
  k->depth = std::make_shared<const FinalDepth>(*depth);
  k->reference = TrackingReference::fromDepthMap(*depth, i, SE3());
  return k;
}

}  // namespace semap::slam::synthetic
