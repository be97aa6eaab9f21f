// One input image ready for SLAM: rectified colour (for point colours and previews) and the
// grey pyramid with gradients that tracking and the depth filter read. Immutable once made,
// shared between threads by pointer.
#pragma once

#include <memory>
#include <opencv2/core.hpp>
#include <string>

#include "core/image_pyramid.h"

namespace semap::slam {

// Five levels: tracking runs coarse to fine from 1/16 resolution down to the coarsest level at
// least 320 pixels wide (TrackerOptions::finest_width; docs/architecture.md §4).
inline constexpr int kPyramidLevels = 5;

struct Frame {
  // Without `finest_gradients` the pyramid leaves out level 0's gradients: at 640 x 480 the
  // tracker stops at level 1, and only keyframes need them (withFinestGradients).
  Frame(int index_, double timestamp_, cv::Mat colour_, const cv::Mat& grey,
        const PinholeCamera& camera, std::string name_ = {}, bool finest_gradients = true)
      : index(index_),
        timestamp(timestamp_),
        name(std::move(name_)),
        colour(std::move(colour_)),
        pyramid(grey, camera, kPyramidLevels, finest_gradients) {}

  int index;         // position in the input, from 0
  double timestamp;  // seconds, as in TUM files
  std::string name;  // the input's name for it (InputFrame::name); empty in tests
  cv::Mat colour;    // CV_8UC3, rectified, BGR
  ImagePyramid pyramid;

  const PinholeCamera& camera() const { return pyramid.level(0).camera; }
  const cv::Mat& grey() const { return pyramid.level(0).image; }
};

using FramePtr = std::shared_ptr<const Frame>;

// A keyframe's frame as the archive of finalised keyframes keeps it: its images shared, less
// the finest level's gradients (3.7 MB at 640 x 480), which only refining its depth map and
// propagating a map into it read; both are over once the keyframe is final.
inline FramePtr withoutFinestGradients(const Frame& frame) {
  auto out = std::make_shared<Frame>(frame);
  out->pyramid = frame.pyramid.withoutFinestGradient();
  return out;
}

// A frame that becomes a keyframe: itself if it has level 0's gradients, else a copy with
// them (its other images shared). A depth map refines and propagates there.
inline FramePtr withFinestGradients(FramePtr frame) {
  if (frame->pyramid.hasFinestGradient()) return frame;
  auto out = std::make_shared<Frame>(*frame);
  out->pyramid = frame->pyramid.withFinestGradient();
  return out;
}

}  // namespace semap::slam
