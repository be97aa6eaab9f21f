// A FrameSource that renders a synthetic scene along a trajectory on demand, for tests of the
// parts that read a whole clip (board calibration, self-calibration).
#pragma once

#include <string>
#include <utility>
#include <vector>

#include "core/camera.h"
#include "slam/frame_source.h"
#include "synth/renderer.h"
#include "synth/scene.h"
#include "synth/trajectory.h"

namespace semap::slam {

// Frames rendered on demand from a scene and a trajectory.
class RenderedClip : public FrameSource {
 public:
  RenderedClip(synth::Scene scene, const std::string& trajectory, int frames, PinholeCamera camera,
               uint32_t seed = 1)
      : scene_(std::move(scene)),
        poses_(synth::makeTrajectory(scene_, trajectory, frames, seed)),
        camera_(camera) {}
  std::optional<InputFrame> next() override {
    if (next_ >= static_cast<int>(poses_.size())) return std::nullopt;
    InputFrame f;
    f.index = next_;
    f.timestamp = next_ / synth::kFramesPerSecond;
    f.image = synth::render(scene_, camera_, poses_[static_cast<size_t>(next_)]).rgb;
    ++next_;
    return f;
  }
  int frameCount() const override { return static_cast<int>(poses_.size()); }
  cv::Size frameSize() const override { return {camera_.width, camera_.height}; }
  std::string description() const override { return "rendered " + scene_.name; }

 private:
  synth::Scene scene_;
  std::vector<SE3> poses_;
  PinholeCamera camera_;
  int next_ = 0;
};

}  // namespace semap::slam
