// What the SLAM stages send each other (docs/architecture.md §4): the tracking stage sends the
// depth-mapping stage one numbered step per frame it handled, and the depth-mapping stage sends
// the keyframe-graph stage each finalised keyframe, or word that the map was reset.
#pragma once

#include <memory>
#include <variant>

#include "slam/affine_brightness.h"
#include "slam/keyframe.h"
#include "slam/two_view_initialiser.h"

namespace semap::slam {

// A new map from its first keyframe: seeded by the two-view result, or random without one.
struct InitialiseStep {
  FramePtr frame;
  int new_keyframe = -1;
  std::shared_ptr<const TwoViewResult> two_view;
};

// A tracked frame: it may refine the depth map, or become a new keyframe.
struct TrackStep {
  FramePtr frame;
  int keyframe = -1;      // the keyframe it was tracked against
  int new_keyframe = -1;  // id of the keyframe it becomes; -1 for none
  SE3 keyframe_from_frame;
  AffineBrightness brightness;  // of the frame against the keyframe
  bool refine = false;          // update the depth map with this frame
};

// A lost frame found again in `keyframe`: it becomes a new keyframe propagated from there.
struct RelocaliseStep {
  FramePtr frame;
  int keyframe = -1;
  int new_keyframe = -1;
  SE3 keyframe_from_frame;
};

// The map collapsed: forget it.
struct ResetStep {};

// `seq` numbers the steps, and with them the depth map versions (slam/reference_board.h).
struct MappingStep {
  int seq = 0;
  std::variant<InitialiseStep, TrackStep, RelocaliseStep, ResetStep> body;
};

struct GraphReset {};
using GraphMessage = std::variant<KeyframePtr, GraphReset>;

}  // namespace semap::slam
