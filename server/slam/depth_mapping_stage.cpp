#include "slam/depth_mapping_stage.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <optional>
#include <stdexcept>

#include "core/latency.h"
#include "core/log.h"

namespace semap::slam {

DepthMappingStage::DepthMappingStage(const StageContext& context, BoundedQueue<MappingStep>& input,
                                     BoundedQueue<GraphMessage>& output, ReferenceBoard& board)
    : context_(context),
      options_(context.options),
      input_(input),
      output_(output),
      board_(board),
      tracked_level_(finestTrackingLevel(options_.tracker, context.camera.width)),
      aligned_level_(std::min({tracked_level_, options_.optimiser.bundle.level,
                               options_.optimiser.sim3.finest_level})) {}

void DepthMappingStage::start(std::function<void(std::exception_ptr)> fail) {
  thread_.start(
      "slam-mapping", [this] { run(); }, std::move(fail));
}

void DepthMappingStage::run() {
  int last_seq = 0;
  while (auto step = input_.pop()) {
    const auto start = std::chrono::steady_clock::now();
    const int seq = step->seq;
    last_seq = seq;
    std::visit(
        [&](const auto& body) {
          using Step = std::decay_t<decltype(body)>;
          if constexpr (std::is_same_v<Step, InitialiseStep>)
            initialiseMap(body);
          else if constexpr (std::is_same_v<Step, TrackStep>)
            mapFrame(seq, body);
          else if constexpr (std::is_same_v<Step, RelocaliseStep>)
            relocaliseMap(seq, body);
          else
            resetMap();
        },
        step->body);
    snapshotKeyframe();
    board_.publish(
        seq, depth_ ? TrackingReference::fromDepthMap(
                          *depth_, current_keyframe_,
                          raw_world_from_keyframe_.at(current_keyframe_), nullptr, tracked_level_)
                    : nullptr);
    const double ms = millisecondsSince(start);
    context_.counters.update([&](SlamStats& s) {
      s.mapping.total_ms += ms;
      ++s.mapping.count;
    });
  }
  if (depth_) finaliseKeyframe(last_seq + 1);
  output_.close();
}

void DepthMappingStage::initialiseMap(const InitialiseStep& step) {
  depth_ = std::make_unique<DepthMap>(withFinestGradients(step.frame), options_.depth);
  if (!step.two_view) {
    depth_->initialiseRandom(options_.seed);
  } else {
    const TwoViewResult& seed = *step.two_view;
    // Sparse triangulated seeds, then the depth filter over the frames since the reference
    // whose bundle-adjusted poses are good for stereo, in order: each baseline narrows the
    // search for the next, as in tracking. (Stereo against the last view alone searched
    // whole epipolar lines at a wide baseline and mismatched most pixels.)
    for (size_t i = 0; i < seed.pixels.size(); ++i) {
      const float d = seed.idepths[i];
      depth_->seed(static_cast<int>(std::lround(seed.pixels[i].x())),
                   static_cast<int>(std::lround(seed.pixels[i].y())), d, 0.01f * d * d);
    }
    for (size_t f = 0; f < seed.frames_from_reference.size(); ++f) {
      if (!seed.stereo[f]) continue;
      depth_->observe(*seed.frames_from_reference[f].first, seed.frames_from_reference[f].second);
      depth_->regularise();
    }
    depth_->scale(1.0f / depth_->meanIdepth());  // the first keyframe's mean is 1
  }
  current_keyframe_ = step.new_keyframe;
  current_parent_ = -1;
  raw_world_from_keyframe_[current_keyframe_] = SE3();
}

void DepthMappingStage::mapFrame(int seq, const TrackStep& step) {
  if (!depth_) throw std::logic_error("slam: a tracked frame without a map");
  const SE3 current_from_frame = raw_world_from_keyframe_.at(current_keyframe_).inverse() *
                                 raw_world_from_keyframe_.at(step.keyframe) *
                                 step.keyframe_from_frame;
  if (step.new_keyframe >= 0) {
    const int parent = current_keyframe_;
    DepthMap next =
        depth_->propagate(withFinestGradients(step.frame), current_from_frame.inverse());
    if (log::enabled(log::Level::Debug))
      log::debug("depth",
                 "keyframe " + std::to_string(step.new_keyframe) + " at frame " +
                     std::to_string(step.frame->index) + ": " + std::to_string(next.validCount()) +
                     " of " + std::to_string(depth_->validCount()) +
                     " propagated, mean inverse depth " + std::to_string(next.meanIdepth()));
    finaliseKeyframe(seq);
    depth_ = std::make_unique<DepthMap>(std::move(next));
    current_keyframe_ = step.new_keyframe;
    current_parent_ = parent;
    current_parent_from_keyframe_ = current_from_frame;
    raw_world_from_keyframe_[current_keyframe_] =
        raw_world_from_keyframe_.at(step.keyframe) * step.keyframe_from_frame;
  } else if (step.refine) {
    const ObserveStats stats =
        depth_->observe(*step.frame, current_from_frame.inverse(), step.brightness);
    depth_->regularise();
    if (log::enabled(log::Level::Debug))
      log::debug("depth", "frame " + std::to_string(step.frame->index) + " in keyframe " +
                              std::to_string(current_keyframe_) + ": " +
                              std::to_string(stats.created) + " created, " +
                              std::to_string(stats.updated) + " updated, " +
                              std::to_string(stats.inconsistent) + " inconsistent, " +
                              std::to_string(stats.failed) + " failed; " +
                              std::to_string(depth_->validCount()) + " valid");
    ++refinements_since_snapshot_;
  }
}

void DepthMappingStage::relocaliseMap(int seq, const RelocaliseStep& step) {
  const SE3 new_from_source = step.keyframe_from_frame.inverse();
  std::optional<DepthMap> next;
  if (step.keyframe == current_keyframe_ && depth_) {
    next = depth_->propagate(withFinestGradients(step.frame), new_from_source);
  } else if (const KeyframePtr found = context_.archive.find(step.keyframe)) {
    next = found->depth->propagate(withFinestGradients(step.frame), new_from_source);
  }
  if (!next) throw std::logic_error("slam: relocalised against an unknown keyframe");
  if (depth_) finaliseKeyframe(seq);
  depth_ = std::make_unique<DepthMap>(std::move(*next));
  current_keyframe_ = step.new_keyframe;
  current_parent_ = step.keyframe;
  current_parent_from_keyframe_ = step.keyframe_from_frame;
  raw_world_from_keyframe_[current_keyframe_] =
      raw_world_from_keyframe_.at(step.keyframe) * step.keyframe_from_frame;
}

void DepthMappingStage::resetMap() {
  depth_.reset();
  current_keyframe_ = -1;
  snapshot_keyframe_ = -1;
  raw_world_from_keyframe_.clear();
  context_.archive.clear();
  // The listener hears of the reset in order with the keyframes (both from this thread).
  if (context_.listener) context_.listener->mapReset();
  output_.push(GraphReset{});
}

// The keyframe being refined, as it is now (a copy of its depth; no tracking reference), with
// `frame` as its frame: its depth map's, or the form the archive keeps.
std::shared_ptr<Keyframe> DepthMappingStage::currentKeyframe(FramePtr frame) const {
  auto keyframe = std::make_shared<Keyframe>();
  keyframe->id = current_keyframe_;
  keyframe->frame = frame;
  keyframe->depth = std::make_shared<const FinalDepth>(*depth_, std::move(frame));
  keyframe->raw_world_from_keyframe = raw_world_from_keyframe_.at(current_keyframe_);
  keyframe->parent = current_parent_;
  keyframe->parent_from_keyframe = current_parent_from_keyframe_;
  return keyframe;
}

// A new keyframe's first snapshot, then one every keyframe_snapshot_every refinements.
void DepthMappingStage::snapshotKeyframe() {
  const int every = options_.keyframe_snapshot_every;
  if (context_.listener == nullptr || every <= 0 || !depth_) return;
  if (current_keyframe_ == snapshot_keyframe_ && refinements_since_snapshot_ < every) return;
  snapshot_keyframe_ = current_keyframe_;
  refinements_since_snapshot_ = 0;
  context_.listener->keyframeSnapshot(currentKeyframe(depth_->keyframe()));
}

void DepthMappingStage::finaliseKeyframe(int seq) {
  // The archive keeps the keyframe's frame without its finest-level gradients.
  const std::shared_ptr<Keyframe> keyframe =
      currentKeyframe(withoutFinestGradients(*depth_->keyframe()));
  keyframe->reference =
      TrackingReference::fromDepthMap(*depth_, current_keyframe_, keyframe->raw_world_from_keyframe,
                                      keyframe->frame, aligned_level_);
  context_.archive.add(seq, keyframe);
  context_.counters.update([](SlamStats& s) { ++s.keyframes; });
  // The keyframe goes on now, not after the graph stage's optimiser (the window bundle and
  // the pose graph take up to a second at 640x480, and it may still be at the previous
  // keyframe): the pipeline fuses with the tracking-chained pose, and the optimised ones
  // follow in posesUpdated.
  if (context_.listener)
    context_.listener->keyframeFinalised(
        keyframe, {keyframe->id, Sim3(keyframe->raw_world_from_keyframe), 0});
  output_.push(keyframe);
}

}  // namespace semap::slam
