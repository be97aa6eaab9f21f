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
  explicit FinalDepth(const DepthMap& depth);

  int width() const { return width_; }
  int height() const { return height_; }
  const std::vector<FinalDepthPoint>& points() const { return points_; }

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
