// The keyframe-graph stage of the SLAM system (docs/architecture.md §4), on a thread of its
// own: each finalised keyframe goes into the map optimiser (Sim3 constraints to its
// neighbours, the window bundle, loop closure, the pose graph), and the poses that moved go to
// the listener. It consumes keyframes in order and never feeds back into tracking.
#pragma once

#include "core/bounded_queue.h"
#include "slam/map_optimiser.h"
#include "slam/mapping_steps.h"
#include "slam/stage_context.h"

namespace semap::slam {

class KeyframeGraphStage {
 public:
  KeyframeGraphStage(const StageContext& context, BoundedQueue<GraphMessage>& input);

  // Runs until `input` ends.
  void start(std::function<void(std::exception_ptr)> fail);
  void join() { thread_.join(); }

  // Thread-safe; final after join().
  const MapOptimiser& optimiser() const { return optimiser_; }

 private:
  void run();

  StageContext context_;
  BoundedQueue<GraphMessage>& input_;
  MapOptimiser optimiser_;
  StageThread thread_;
};

}  // namespace semap::slam
