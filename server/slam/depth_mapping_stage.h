// The depth-mapping stage of the SLAM system (docs/architecture.md §4), on a thread of its
// own: the current keyframe's semi-dense depth filter, refined by the tracked frames and
// propagated into each new keyframe. It takes the tracking stage's steps in order, publishes
// the depth map after each (the tracker's reference), hands each finalised keyframe to the
// listener and then the keyframe-graph stage, and with keyframe_snapshot_every shows the
// keyframe it refines.
#pragma once

#include <map>
#include <memory>

#include "core/bounded_queue.h"
#include "slam/depth_map.h"
#include "slam/mapping_steps.h"
#include "slam/reference_board.h"
#include "slam/stage_context.h"

namespace semap::slam {

class DepthMappingStage {
 public:
  DepthMappingStage(const StageContext& context, BoundedQueue<MappingStep>& input,
                    BoundedQueue<GraphMessage>& output, ReferenceBoard& board);

  // Runs until `input` ends, finalises the last keyframe, then closes `output`.
  void start(std::function<void(std::exception_ptr)> fail);
  void join() { thread_.join(); }

 private:
  void run();
  void initialiseMap(const InitialiseStep& step);
  void mapFrame(int seq, const TrackStep& step);
  void relocaliseMap(int seq, const RelocaliseStep& step);
  void resetMap();
  std::shared_ptr<Keyframe> currentKeyframe(FramePtr frame) const;
  void snapshotKeyframe();
  void finaliseKeyframe(int seq);

  StageContext context_;
  const SlamOptions& options_;
  BoundedQueue<MappingStep>& input_;
  BoundedQueue<GraphMessage>& output_;
  ReferenceBoard& board_;
  StageThread thread_;
  // The finest pyramid levels read of a reference: the tracker's snapshot from the finest
  // level it tracks, a finalised keyframe's from the finest of any alignment (the tracker
  // relocalising, the window bundle, the Sim3 alignment). Finer levels are not made.
  const int tracked_level_, aligned_level_;

  // This stage's thread's.
  std::unique_ptr<DepthMap> depth_;  // the current keyframe's; null before a map
  int current_keyframe_ = -1, current_parent_ = -1;
  SE3 current_parent_from_keyframe_;
  std::map<int, SE3> raw_world_from_keyframe_;
  int snapshot_keyframe_ = -1;          // the keyframe last shown by keyframeSnapshot
  int refinements_since_snapshot_ = 0;  // of its depth since then
};

}  // namespace semap::slam
