// Surface normals of a keyframe's points from its inverse-depth map (docs/architecture.md §7): at
// each pixel with an inverse depth, a plane is fitted (least squares, by the smallest eigenvector
// of the covariance) to the 3-D points of the valid pixels in a small window, and its normal
// is turned towards the camera. The CRF's smoothness kernel compares these normals.
#pragma once

#include <array>
#include <opencv2/core.hpp>
#include <utility>

#include "core/camera.h"

namespace semap::map {

struct NormalOptions {
  int radius_px = 2;       // window half size: (2r + 1)^2 pixels
  int min_neighbours = 6;  // valid pixels needed in the window for a plane
  // A neighbour whose depth differs from the centre's by more than this fraction belongs to
  // another surface and is left out, so normals do not bend over depth edges.
  double max_depth_step = 0.05;

  static constexpr std::array<std::pair<const char*, const char*>, 1> kJsonAliases{
      {{"min_neighbors", "min_neighbours"}}};  // the spelling before the code took one
  // Every field, for JSON (core/json_fields.h).
  template <class Self, class Visit>
  static void fields(Self& self, Visit&& visit) {
    visit("radius_px", self.radius_px);
    visit("min_neighbours", self.min_neighbours);
    visit("max_depth_step", self.max_depth_step);
  }
};

// CV_32FC3 of unit normals in the camera frame (facing the camera: n . p < 0), zero where no
// plane could be fitted. `inverse_depth` is CV_32F of the camera's size, <= 0 where unknown.
cv::Mat normalsFromInverseDepth(const cv::Mat& inverse_depth, const PinholeCamera& camera,
                                const NormalOptions& options = {});

}  // namespace semap::map
