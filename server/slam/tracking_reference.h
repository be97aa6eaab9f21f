// What the tracker aligns a new frame against: the keyframe's semi-dense points per pyramid
// level (pixel, inverse depth and variance, intensity), built from its depth map. An
// immutable snapshot: the mapping thread publishes one after each update, the tracker reads
// it without locks.
#pragma once

#include <array>
#include <memory>
#include <vector>

#include "slam/depth_map.h"

namespace semap::slam {

struct ReferencePoint {
  float x, y;       // pixel at this level
  float idepth;     // inverse depth, map units
  float variance;   // of the inverse depth
  float intensity;  // keyframe intensity at (x, y)
  float gradient;   // keyframe gradient magnitude at (x, y), grey levels per pixel
};

struct TrackingReference {
  int keyframe_id = -1;
  FramePtr keyframe;
  SE3 raw_world_from_keyframe;  // the tracker's chained pose of the keyframe
  std::array<std::vector<ReferencePoint>, kPyramidLevels> levels;
  float mean_idepth = 1;

  // Level 0 takes every valid smoothed hypothesis; each coarser level the inverse-variance
  // weighted mean of the valid pixels of each 2x2 block. `keyframe`: the frame the reference
  // names, as the archive keeps it (withoutFinestGradients); null for the map's own. Levels
  // finer than `finest_level` are left empty, where nothing aligns against the reference: the
  // tracker's snapshot below its finest tracked level, a finalised keyframe below the finest
  // level of any alignment.
  static std::shared_ptr<const TrackingReference> fromDepthMap(const DepthMap& depth,
                                                               int keyframe_id,
                                                               const SE3& raw_world_from_keyframe,
                                                               FramePtr keyframe = nullptr,
                                                               int finest_level = 0);

  // One level's points as an image (CV_32FC2: inverse depth, variance; 0 where none), for
  // depth residuals against this keyframe. Made on each call, for the alignment that needs
  // it: kept, a keyframe's would take 4.8 MB at 640 x 480.
  cv::Mat denseLevel(int level) const;
};

using ReferencePtr = std::shared_ptr<const TrackingReference>;

}  // namespace semap::slam
