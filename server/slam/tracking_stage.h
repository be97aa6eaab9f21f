// The tracking stage of the SLAM system (docs/architecture.md §4), on a thread of its own:
// initialisation, SE3 tracking against the newest depth map it may use, keyframe decisions,
// relocalisation after loss and a reset when the map collapses. It reads frames from `input`
// and sends one numbered mapping step per frame it handled (or none, live, when mapping is
// behind); it never waits for the graph stage.
#pragma once

#include <map>
#include <optional>
#include <vector>

#include "core/bounded_queue.h"
#include "slam/feature_alignment.h"
#include "slam/mapping_steps.h"
#include "slam/reference_board.h"
#include "slam/se3_tracker.h"
#include "slam/stage_context.h"
#include "slam/two_view_initialiser.h"

namespace semap::slam {

class TrackingStage {
 public:
  TrackingStage(const StageContext& context, BoundedQueue<FramePtr>& input,
                BoundedQueue<MappingStep>& output, ReferenceBoard& board);

  // Runs until `input` ends, then closes `output`.
  void start(std::function<void(std::exception_ptr)> fail);
  void join() { thread_.join(); }

  // After join(): every frame's record, by frame index.
  const std::vector<FrameRecord>& records() const { return records_; }

 private:
  enum class Mode { kInitialising, kTracking, kLost };

  void run();
  void send(MappingStep step);
  void startMap(const FramePtr& keyframe_frame);
  void initialise(const FramePtr& frame);
  TrackingState classify(const TrackingResult& r) const;
  int referenceVersion() const;
  std::pair<int, ReferencePtr> reference();
  void track(const FramePtr& frame, std::optional<SE3> raw_guess = std::nullopt);
  void lose(const FramePtr& frame);
  void relocalise(const FramePtr& frame);
  bool relocaliseByFeatures(const FramePtr& frame, int version);
  void relocaliseAt(const FramePtr& frame, const TrackingReference& candidate,
                    const TrackingResult& result);
  FrameRecord& record(const Frame& frame);
  void publishRecord(const FrameRecord& r);
  void rememberPose(const SE3& raw_world_from_frame, double timestamp);
  void forgetMotion(const SE3& raw_world_from_frame, double timestamp);
  SE3 predictedPose(double timestamp) const;
  std::optional<SE3> initialiserPose(const TwoViewResult& two_view, const FramePtr& frame) const;

  StageContext context_;
  const SlamOptions& options_;
  BoundedQueue<FramePtr>& input_;
  BoundedQueue<MappingStep>& output_;
  ReferenceBoard& board_;
  StageThread thread_;

  // This stage's thread's.
  Mode mode_ = Mode::kInitialising;
  TwoViewInitialiser initialiser_;
  std::vector<FramePtr> init_buffer_;  // the initialiser's reference and the frames after it
  // The next step's number; the step the tracker must see before tracking again (a new map or
  // a relocalisation); the step whose keyframe has not reached the depth map yet (-1: none).
  int next_seq_ = 1, sync_seq_ = 0, pending_keyframe_seq_ = -1, next_keyframe_id_ = 0;
  int init_frame_ = -1, keyframes_since_init_ = 0;
  SE3 raw_previous_, raw_before_previous_;         // raw_world_from_frame of the last two poses
  double t_previous_ = 0, t_before_previous_ = 0;  // and their frames' timestamps
  bool have_previous_ = false, have_velocity_ = false;
  AffineBrightness brightness_;   // of the last well-tracked frame, against its keyframe
  int brightness_keyframe_ = -1;  // that keyframe
  std::vector<FrameRecord> records_;
  std::map<int, OrbFeatures> keyframe_features_;  // by keyframe id, for relocalisation
  int lost_streak_ = 0;                           // frames relocalisation has failed on
};

}  // namespace semap::slam
