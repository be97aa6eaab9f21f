// A finalised keyframe: its frame, its final depth, and where the tracker put it
// (the raw chain of relative poses, before any pose-graph correction).
#pragma once

#include <memory>

#include "core/transform.h"
#include "slam/final_depth.h"
#include "slam/tracking_reference.h"

namespace semap::slam {

struct Keyframe {
  int id = -1;
  FramePtr frame;
  std::shared_ptr<const FinalDepth> depth;
  ReferencePtr reference;  // its points per level, for Sim3 alignment and relocalisation
  int parent = -1;         // the keyframe it was propagated from (-1 for the first)
  SE3 parent_from_keyframe;
  SE3 raw_world_from_keyframe;  // chained tracking poses
};

using KeyframePtr = std::shared_ptr<const Keyframe>;

// A keyframe's pose in the optimised map; the revision grows with every change.
struct KeyframePose {
  int id = -1;
  Sim3 world_from_keyframe;
  int revision = 0;
};

}  // namespace semap::slam
