// The SLAM system of docs/architecture.md §3 and §4: three stages, each a class with its own
// thread and state, joined by bounded queues of typed messages (slam/mapping_steps.h): tracking
// (slam/tracking_stage.h: initialisation, SE3 tracking, keyframe decisions, relocalisation),
// depth mapping (slam/depth_mapping_stage.h: depth filter, keyframe creation and finalisation)
// and the keyframe graph (slam/keyframe_graph_stage.h: Sim3 constraints, loop closure, pose
// graph). They share only what slam/stage_context.h holds.
//
// Determinism: the tracker tracks the frame it sends as mapping step s against the depth map
// as it was after step s - 2 (a fixed lag of one frame), so tracking and mapping overlap, yet
// a file source gives the same result on every run and every machine load. The graph thread
// consumes keyframes in order and never feeds back into tracking.
//
//   SlamSystem slam(camera, options);
//   for (each frame) slam.addFrame(frame);   // blocks when the tracker is behind
//   slam.finish();                           // drains every stage; rethrows a stage's error
//   slam.trajectory(); slam.keyframes(); ...
#pragma once

#include <atomic>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "core/calibration.h"
#include "slam/keyframe.h"
#include "slam/slam_options.h"

namespace semap::slam {

enum class TrackingState {
  kInitialising,           // no map yet
  kWaitingForTranslation,  // the camera only rotates: no depth can be measured yet
  kOk,
  kWeak,  // pose kept, not used to refine depth
  kLost,  // no pose
  kRelocalised,
};

const char* stateName(TrackingState state);

struct FrameRecord {
  int index = -1;
  double timestamp = 0;
  TrackingState state = TrackingState::kInitialising;
  int keyframe = -1;  // the keyframe the pose is relative to; -1 without pose
  SE3 keyframe_from_frame;
  // The tracking-chained pose (the frame of Keyframe::raw_world_from_keyframe), when it has one.
  SE3 raw_world_from_frame;
  float quality = 0, usage = 0;
  bool hasPose() const { return keyframe >= 0; }
};

struct StageTiming {
  double total_ms = 0;
  int count = 0;
  double meanMs() const { return count > 0 ? total_ms / count : 0; }
};

struct SlamStats {
  int frames_in = 0, frames_dropped = 0, frames_tracked = 0, frames_lost = 0;
  int frames_not_mapped = 0;  // live: tracked, but mapping was behind (no depth refinement)
  int keyframes = 0, relocalisations = 0, resets = 0, initialisation_attempts = 0;
  StageTiming tracking, mapping, graph, initialisation;
  OptimiserStats optimiser;
};

// What the pipeline hears while the system runs (called from the SLAM threads).
class SlamListener {
 public:
  virtual ~SlamListener() = default;
  // Before the first frame (runSlam's thread): the camera it maps with, as given,
  // self-calibrated or assumed.
  virtual void calibrated(const Calibration& /*calibration*/) {}
  virtual void frameTracked(const FrameRecord& /*record*/) {}
  // A live source's frame was pushed out before the tracker saw it (addFrame's thread).
  virtual void frameDropped() {}
  // A keyframe's depth is final (the mapping thread, before the optimiser has it: `pose` is
  // the tracking-chained one; the optimised poses come in posesUpdated from the graph thread).
  virtual void keyframeFinalised(const KeyframePtr& /*keyframe*/, const KeyframePose& /*pose*/) {}
  // The keyframe the depth filter refines, as it is now (the mapping thread, before that
  // keyframe's keyframeFinalised; no tracking reference): with
  // SlamOptions::keyframe_snapshot_every only.
  virtual void keyframeSnapshot(const KeyframePtr& /*keyframe*/) {}
  virtual void posesUpdated(const std::vector<KeyframePose>& /*poses*/) {}
  virtual void mapReset() {}  // the mapping thread, in order with keyframeFinalised
};

class SlamSystem {
 public:
  SlamSystem(const PinholeCamera& camera, const SlamOptions& options,
             SlamListener* listener = nullptr);
  ~SlamSystem();
  SlamSystem(const SlamSystem&) = delete;
  SlamSystem& operator=(const SlamSystem&) = delete;

  // Frames must come in order with the camera's size (rectified). A file source blocks
  // here when the tracker is behind; a live one (options.live) drops its oldest waiting frame
  // instead (counted in SlamStats::frames_dropped).
  void addFrame(FramePtr frame);
  // Ends the input, drains every stage, finalises the last keyframe, joins the threads.
  // Rethrows the first error a stage hit.
  void finish();

  // After finish():
  const std::vector<FrameRecord>& frames() const;
  // world_from_camera per frame that has a pose, from the optimised keyframe poses.
  std::vector<std::pair<double, Sim3>> trajectory() const;
  std::vector<std::pair<KeyframePtr, KeyframePose>> keyframes() const;
  SlamStats stats() const;
  const PinholeCamera& camera() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace semap::slam
