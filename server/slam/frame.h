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
  Frame(int index_, double timestamp_, cv::Mat colour_, const cv::Mat& grey,
        const PinholeCamera& camera, std::string name_ = {})
      : index(index_),
        timestamp(timestamp_),
        name(std::move(name_)),
        colour(std::move(colour_)),
        pyramid(grey, camera, kPyramidLevels) {}

  int index;         // position in the input, from 0
  double timestamp;  // seconds, as in TUM files
  std::string name;  // the input's name for it (InputFrame::name); empty in tests
  cv::Mat colour;    // CV_8UC3, rectified, BGR
  ImagePyramid pyramid;

  const PinholeCamera& camera() const { return pyramid.level(0).camera; }
  const cv::Mat& grey() const { return pyramid.level(0).image; }
};

using FramePtr = std::shared_ptr<const Frame>;

}  // namespace semap::slam
