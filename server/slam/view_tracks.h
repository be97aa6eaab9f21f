// Point tracks over the first part of a video, for self-calibration: corners followed frame to
// frame with Lucas-Kanade (checked backward), recorded only at "views", frames chosen as the
// camera moves on (the tracks have moved far enough or enough of them are lost), and topped up
// with new corners at each view. Pixels are the input's, distortion included.
#pragma once

#include <Eigen/Core>
#include <opencv2/core.hpp>
#include <utility>
#include <vector>

#include "slam/frame_source.h"

namespace semap::slam {

struct ViewTrackOptions {
  int max_frames = 300;  // frames read from the start of the input
  int max_views = 40;
  int features = 300;               // corners alive at each view, topped up to this
  double min_corner_distance = 12;  // px at the working width
  // A new view once the tracks' median motion since the last one reaches this share of the
  // image width, or fewer than `min_survival` of the last view's tracks are still followed.
  double view_motion = 0.08;
  double min_survival = 0.7;
  float max_forward_backward_px = 0.5f;
  int working_width = 640;  // wider frames are tracked scaled down (pixels reported full size)

  // Every field, for JSON (core/json_fields.h).
  template <class Self, class Visit>
  static void fields(Self& self, Visit&& visit) {
    visit("max_frames", self.max_frames);
    visit("max_views", self.max_views);
    visit("features", self.features);
    visit("min_corner_distance", self.min_corner_distance);
    visit("view_motion", self.view_motion);
    visit("min_survival", self.min_survival);
    visit("max_forward_backward_px", self.max_forward_backward_px);
    visit("working_width", self.working_width);
  }
};

struct ViewTracks {
  cv::Size size;  // the input's frame size
  int frames_read = 0;
  std::vector<int> view_frames;  // the input frame index of each view
  // Per track, its pixel in each view that saw it, in view order (at least two views each).
  std::vector<std::vector<std::pair<int, Eigen::Vector2d>>> tracks;
};

ViewTracks collectViewTracks(FrameSource& source, const ViewTrackOptions& options);

}  // namespace semap::slam
