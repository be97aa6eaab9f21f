#include "slam/slam_system.h"

#include <map>
#include <mutex>
#include <stdexcept>

#include "core/bounded_queue.h"
#include "slam/depth_mapping_stage.h"
#include "slam/keyframe_graph_stage.h"
#include "slam/mapping_steps.h"
#include "slam/reference_board.h"
#include "slam/stage_context.h"
#include "slam/tracking_stage.h"

namespace semap::slam {
const char* stateName(TrackingState state) {
  switch (state) {
    case TrackingState::kInitialising:
      return "initialising";
    case TrackingState::kWaitingForTranslation:
      return "waiting_for_translation";
    case TrackingState::kOk:
      return "ok";
    case TrackingState::kWeak:
      return "weak";
    case TrackingState::kLost:
      return "lost";
    case TrackingState::kRelocalised:
      return "relocalised";
  }
  return "unknown";
}

// Finalised keyframes waiting for the graph stage (its window bundle takes a quarter of a
// second each at 640 x 480). They are in the archive anyway, so the queue holds pointers and
// costs nothing; deep enough that the depth filter never waits on the graph.
constexpr size_t kKeyframeQueue = 8;

// The three stages and the queues between them: frames -> tracking -> mapping steps -> depth
// mapping -> keyframes -> keyframe graph. A stage that fails closes every queue, so that the
// others end too, and its error is the one finish() rethrows.
struct SlamSystem::Impl {
  Impl(const PinholeCamera& camera_, const SlamOptions& options_, SlamListener* listener)
      : camera(camera_),
        options(options_),
        context{camera, options, listener, counters, archive},
        input(static_cast<size_t>(options.live ? options.live_queue : options.queue_capacity)),
        steps(static_cast<size_t>(options.live ? options.live_queue : options.queue_capacity)),
        keyframes(kKeyframeQueue),
        tracking(context, input, steps, board),
        mapping(context, steps, keyframes, board),
        graph(context, keyframes) {}

  PinholeCamera camera;
  SlamOptions options;
  SlamCounters counters;
  KeyframeArchive archive;
  StageContext context;
  BoundedQueue<FramePtr> input;
  BoundedQueue<MappingStep> steps;
  BoundedQueue<GraphMessage> keyframes;
  ReferenceBoard board;
  TrackingStage tracking;
  DepthMappingStage mapping;
  KeyframeGraphStage graph;
  bool finished = false;

  mutable std::mutex error_mutex;
  std::exception_ptr error;  // the first stage error

  void fail(std::exception_ptr e) {
    {
      std::lock_guard lock(error_mutex);
      if (!error) error = e;
    }
    input.close();
    steps.close();
    keyframes.close();
    board.fail();
  }
  void join() {
    tracking.join();
    mapping.join();
    graph.join();
  }
};

SlamSystem::SlamSystem(const PinholeCamera& camera, const SlamOptions& options,
                       SlamListener* listener) {
  options.validate();
  camera.validate();
  impl_ = std::make_unique<Impl>(camera, options, listener);
  Impl* impl = impl_.get();
  const auto fail = [impl](std::exception_ptr e) { impl->fail(e); };
  impl->tracking.start(fail);
  impl->mapping.start(fail);
  impl->graph.start(fail);
}

SlamSystem::~SlamSystem() {
  if (!impl_->finished) {
    impl_->fail(std::make_exception_ptr(std::runtime_error("slam: stopped")));
    impl_->join();
  }
}

void SlamSystem::addFrame(FramePtr frame) {
  if (impl_->finished) throw std::logic_error("slam: addFrame after finish");
  impl_->camera.checkImageSize(frame->grey().cols, frame->grey().rows);
  impl_->counters.update([](SlamStats& s) { ++s.frames_in; });
  const int dropped = impl_->options.live ? impl_->input.pushEvictingOldest(std::move(frame))
                                          : (impl_->input.push(std::move(frame)) ? 0 : -1);
  if (dropped < 0) {
    std::lock_guard lock(impl_->error_mutex);
    if (impl_->error) std::rethrow_exception(impl_->error);
  }
  if (dropped != 0) {
    impl_->counters.update([](SlamStats& s) { ++s.frames_dropped; });
    if (impl_->context.listener != nullptr) impl_->context.listener->frameDropped();
  }
}

void SlamSystem::finish() {
  if (impl_->finished) return;
  impl_->input.close();
  impl_->join();
  impl_->finished = true;
  std::lock_guard lock(impl_->error_mutex);
  if (impl_->error) std::rethrow_exception(impl_->error);
}

const std::vector<FrameRecord>& SlamSystem::frames() const { return impl_->tracking.records(); }

std::vector<std::pair<double, Sim3>> SlamSystem::trajectory() const {
  std::vector<std::pair<double, Sim3>> out;
  const MapOptimiser& optimiser = impl_->graph.optimiser();
  for (const FrameRecord& r : impl_->tracking.records()) {
    if (!r.hasPose() || !optimiser.hasKeyframe(r.keyframe)) continue;
    out.emplace_back(r.timestamp,
                     optimiser.worldFromKeyframe(r.keyframe) * Sim3(r.keyframe_from_frame));
  }
  return out;
}

std::vector<std::pair<KeyframePtr, KeyframePose>> SlamSystem::keyframes() const {
  std::map<int, KeyframePtr> by_id;
  for (const KeyframePtr& keyframe : impl_->archive.all()) by_id[keyframe->id] = keyframe;
  std::vector<std::pair<KeyframePtr, KeyframePose>> out;
  for (const KeyframePose& pose : impl_->graph.optimiser().poses())
    if (by_id.count(pose.id)) out.emplace_back(by_id[pose.id], pose);
  return out;
}

SlamStats SlamSystem::stats() const {
  SlamStats s = impl_->counters.get();
  s.optimiser = impl_->graph.optimiser().stats();
  return s;
}

const PinholeCamera& SlamSystem::camera() const { return impl_->camera; }

}  // namespace semap::slam
