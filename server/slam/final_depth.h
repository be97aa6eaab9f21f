// A finalised keyframe's depth: only its valid hypotheses, in row-major order, with what the
// exports, the semantic map and relocalisation read of them. A keyframe keeps this instead of
// its whole depth filter (a 640 x 480 filter is 6 MB; its valid cells a fifth of that).
#pragma once

#include <cstdint>
#include <vector>

#include "slam/depth_map.h"

namespace semap::slam {

struct FinalDepthPoint {
  uint16_t x = 0, y = 0;
  int16_t validity = 0;
  float idepth = 0;             // smoothed, in the keyframe's map units
  float variance = 0;           // of the filter's own inverse depth (propagation grows it)
  float variance_smoothed = 0;  // of the smoothed one
};

class FinalDepth {
 public:
  // `keyframe`: the map's keyframe as the archive keeps it (withoutFinestGradients); null for
  // the map's own.
  explicit FinalDepth(const DepthMap& depth, FramePtr keyframe = nullptr);

  int width() const { return width_; }
  int height() const { return height_; }
  const std::vector<FinalDepthPoint>& points() const { return points_; }

  // Its measured hypotheses (validity above 0) as an image (CV_32FC2: smoothed inverse depth
  // and variance; 0 where none), equal to the finest level of TrackingReference::fromDepthMap
  // of the same map, which a finalised keyframe's reference leaves out.
  cv::Mat denseIdepth() const;

  // DepthMap::propagate of the map this was made from: the next keyframe's map after a
  // relocalisation against this one.
  DepthMap propagate(FramePtr new_keyframe, const SE3& new_from_this) const;

 private:
  FramePtr keyframe_;
  DepthFilterOptions options_;
  int width_, height_;
  std::vector<FinalDepthPoint> points_;
};

}  // namespace semap::slam
