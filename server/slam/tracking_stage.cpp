#include "slam/tracking_stage.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <optional>
#include <stdexcept>

#include "core/latency.h"
#include "core/log.h"

namespace semap::slam {

TrackingStage::TrackingStage(const StageContext& context, BoundedQueue<FramePtr>& input,
                             BoundedQueue<MappingStep>& output, ReferenceBoard& board)
    : context_(context),
      options_(context.options),
      input_(input),
      output_(output),
      board_(board),
      initialiser_(context.options.initialiser) {}

void TrackingStage::start(std::function<void(std::exception_ptr)> fail) {
  thread_.start(
      "slam-tracking", [this] { run(); }, std::move(fail));
}

FrameRecord& TrackingStage::record(const Frame& frame) {
  if (frame.index < 0) throw std::invalid_argument("slam: negative frame index");
  const auto index = static_cast<size_t>(frame.index);
  if (records_.size() <= index) records_.resize(index + 1);
  FrameRecord& r = records_[index];
  r = FrameRecord{};
  r.index = frame.index;
  r.timestamp = frame.timestamp;
  return r;
}

void TrackingStage::publishRecord(const FrameRecord& r) {
  context_.counters.update([&](SlamStats& s) {
    if (r.hasPose()) ++s.frames_tracked;
    if (r.state == TrackingState::kLost) ++s.frames_lost;
  });
  if (context_.listener) context_.listener->frameTracked(r);
}

void TrackingStage::rememberPose(const SE3& raw_world_from_frame, double timestamp) {
  raw_before_previous_ = raw_previous_;
  t_before_previous_ = t_previous_;
  have_velocity_ = have_previous_;
  raw_previous_ = raw_world_from_frame;
  t_previous_ = timestamp;
  have_previous_ = true;
}

void TrackingStage::forgetMotion(const SE3& raw_world_from_frame, double timestamp) {
  raw_previous_ = raw_world_from_frame;
  t_previous_ = timestamp;
  have_previous_ = true;
  have_velocity_ = false;
}

// Constant velocity: the last motion, scaled to the time since the last pose. Frames a live
// source dropped, or a variable frame rate, make that time several of the last step's.
SE3 TrackingStage::predictedPose(double timestamp) const {
  if (!have_velocity_) return raw_previous_;
  const SE3 step = raw_before_previous_.inverse() * raw_previous_;
  const double last = t_previous_ - t_before_previous_, now = timestamp - t_previous_;
  // Intervals within 1 ‰ are one frame rate's (TUM's six decimals differ in the last).
  if (!(last > 0) || !(now > 0) || std::abs(now - last) <= 1e-3 * last) return raw_previous_ * step;
  return raw_previous_ * SE3::exp(step.log() * (now / last));
}

void TrackingStage::run() {
  while (auto frame = input_.pop()) {
    const auto start = std::chrono::steady_clock::now();
    if (mode_ == Mode::kInitialising)
      initialise(*frame);
    else if (mode_ == Mode::kLost)
      relocalise(*frame);
    else
      track(*frame);
    const double ms = millisecondsSince(start);
    context_.counters.update([&](SlamStats& s) {
      s.tracking.total_ms += ms;
      ++s.tracking.count;
    });
  }
  output_.close();
}

void TrackingStage::send(MappingStep step) {
  // Live, a frame that only refines the depth map is skipped when mapping is behind (its
  // pose stands; the next frames refine): the tracker never waits for the depth filter.
  const auto* tracked = std::get_if<TrackStep>(&step.body);
  if (options_.live && tracked != nullptr && tracked->new_keyframe < 0 && !output_.tryPush(step)) {
    context_.counters.update([](SlamStats& s) { ++s.frames_not_mapped; });
    return;
  }
  if (!output_.push(std::move(step))) throw std::runtime_error("slam: mapping queue closed");
}

void TrackingStage::startMap(const FramePtr& keyframe_frame) {
  init_frame_ = keyframe_frame->index;
  keyframes_since_init_ = 1;
  mode_ = Mode::kTracking;
  pending_keyframe_seq_ = -1;
  brightness_ = {};
  forgetMotion(SE3(), keyframe_frame->timestamp);
  FrameRecord& r = record(*keyframe_frame);
  r.state = TrackingState::kOk;
  r.keyframe = next_keyframe_id_ - 1;
  r.quality = r.usage = 1;
  r.raw_world_from_frame = raw_previous_;
  publishRecord(r);
}

void TrackingStage::initialise(const FramePtr& frame) {
  if (options_.initialisation == "random") {
    MappingStep step{next_seq_, InitialiseStep{frame, next_keyframe_id_++, nullptr}};
    sync_seq_ = next_seq_++;
    send(std::move(step));
    startMap(frame);
    return;
  }
  const auto start = std::chrono::steady_clock::now();
  TwoViewResult result;
  const InitialiserStatus status = initialiser_.addFrame(frame, &result);
  const double ms = millisecondsSince(start);
  context_.counters.update([&](SlamStats& s) {
    s.initialisation.total_ms += ms;
    ++s.initialisation.count;
    if (status == InitialiserStatus::kSucceeded || status == InitialiserStatus::kFailed)
      ++s.initialisation_attempts;
  });
  if (initialiser_.reference() == frame) init_buffer_.clear();
  init_buffer_.push_back(frame);
  if (status != InitialiserStatus::kSucceeded) {
    FrameRecord& r = record(*frame);
    r.state = status == InitialiserStatus::kWaitingForTranslation
                  ? TrackingState::kWaitingForTranslation
                  : TrackingState::kInitialising;
    publishRecord(r);
    if (static_cast<int>(init_buffer_.size()) >= options_.max_initialisation_frames) {
      initialiser_.reset();  // the next frame becomes the reference
      init_buffer_.clear();
    }
    return;
  }
  log::info("slam", "initialised from frames " + std::to_string(result.reference->index) + " and " +
                        std::to_string(frame->index) + " (" + std::to_string(result.pixels.size()) +
                        " triangulated points, parallax " + std::to_string(result.parallax_px) +
                        " px)");
  const FramePtr reference = result.reference;
  const auto two_view = std::make_shared<const TwoViewResult>(std::move(result));
  MappingStep step{next_seq_, InitialiseStep{reference, next_keyframe_id_++, two_view}};
  initialiser_.reset();  // the map holds what it needs of the window's frames
  sync_seq_ = next_seq_++;
  send(std::move(step));
  std::vector<FramePtr> buffered;
  buffered.swap(init_buffer_);
  startMap(buffered.front());
  // Tracked and observed like any frame, the stereo frames included: those then count
  // twice, once with the bundle's pose and once with the tracker's. Measured over eight
  // synthetic handheld seeds: mean ATE 1.43 % so, 1.80 % with each observed once. Live,
  // the older ones are left out while newer frames wait, as any frame the tracker is behind
  // on: tracking them all made a gap of 40 frames after them on a slow machine, which the
  // young map did not survive. The newest is always tracked; after frames left out, from
  // the initialiser's pose of it (from the reference's, ten frames of a turn away, the map
  // was lost).
  bool left_out = false;  // whether the frame before this one was
  for (size_t i = 1; i < buffered.size() && mode_ == Mode::kTracking; ++i) {
    if (options_.live && input_.size() > 0 && i + 1 < buffered.size()) {
      left_out = true;
      continue;
    }
    track(buffered[i], left_out ? initialiserPose(*two_view, buffered[i]) : std::nullopt);
    left_out = false;
  }
}

// A held frame's raw_world_from_frame from the initialiser's bundle. The map's scale is the
// bundle's divided by the mean inverse depth, which the depth mapping stage makes 1; the
// triangulated points' mean stands in for it (a guess to track from).
std::optional<SE3> TrackingStage::initialiserPose(const TwoViewResult& two_view,
                                                  const FramePtr& frame) const {
  double mean_idepth = 0;
  for (const float d : two_view.idepths) mean_idepth += d;
  mean_idepth /= static_cast<double>(std::max<size_t>(two_view.idepths.size(), 1));
  for (const auto& [view, frame_from_reference] : two_view.frames_from_reference)
    if (view == frame)
      return SE3(frame_from_reference.rotation(), frame_from_reference.translation() * mean_idepth)
          .inverse();
  return std::nullopt;
}

TrackingState TrackingStage::classify(const TrackingResult& r) const {
  if (!r.valid || r.quality < options_.weak_quality) return TrackingState::kLost;
  return r.quality >= options_.ok_quality ? TrackingState::kOk : TrackingState::kWeak;
}

int TrackingStage::referenceVersion() const { return std::max(next_seq_ - 2, sync_seq_); }

// The depth map to track against and its version. A file source waits for the one a fixed
// lag behind (the same input gives the same map); a live one takes the newest there is,
// waiting only for a new map or a relocalisation to be in it.
std::pair<int, ReferencePtr> TrackingStage::reference() {
  if (options_.live) return board_.waitForNewest(sync_seq_);
  const int version = referenceVersion();
  return {version, board_.waitFor(version)};
}

void TrackingStage::track(const FramePtr& frame, std::optional<SE3> raw_guess_given) {
  const auto [version, reference] = this->reference();
  if (reference->keyframe_id != brightness_keyframe_) {
    // With the prior the brightness is the keyframe's own: a new keyframe is a recent
    // frame, its brightness the next frame's.
    if (options_.tracker.brightness_prior > 0) brightness_ = {};
    brightness_keyframe_ = reference->keyframe_id;
  }
  const SE3 raw_guess = raw_guess_given ? *raw_guess_given : predictedPose(frame->timestamp);
  TrackingResult result =
      trackSE3(*reference, *frame, raw_guess.inverse() * reference->raw_world_from_keyframe,
               brightness_, options_.tracker);
  TrackingState state = classify(result);
  if (state == TrackingState::kLost && (have_velocity_ || raw_guess_given)) {
    // The motion model (or the guess given) can mislead after a sudden stop: try standing
    // still.
    result =
        trackSE3(*reference, *frame, raw_previous_.inverse() * reference->raw_world_from_keyframe,
                 brightness_, options_.tracker);
    state = classify(result);
  }
  if (log::enabled(log::Level::Debug))
    log::debug("track",
               "frame " + std::to_string(frame->index) + " keyframe " +
                   std::to_string(reference->keyframe_id) + " quality " +
                   std::to_string(result.quality) + " usage " + std::to_string(result.usage) +
                   " gain " + std::to_string(result.brightness.gain) + " correlation " +
                   std::to_string(result.correlation) + " points " + std::to_string(result.points));
  if (state == TrackingState::kLost) {
    lose(frame);
    return;
  }
  const SE3 keyframe_from_frame = result.frame_from_keyframe.inverse();
  rememberPose(reference->raw_world_from_keyframe * keyframe_from_frame, frame->timestamp);
  if (state == TrackingState::kOk) brightness_ = result.brightness;

  TrackStep step{frame,
                 reference->keyframe_id,
                 -1,
                 keyframe_from_frame,
                 result.brightness,
                 state == TrackingState::kOk};
  if (state == TrackingState::kOk && version >= pending_keyframe_seq_) {
    const double distance = keyframe_from_frame.translation().norm() * reference->mean_idepth;
    const double d = distance / options_.keyframe_distance;
    const double u = (1.0 - result.usage) / options_.keyframe_usage;
    if (d * d + u * u > 1.0) {
      step.new_keyframe = next_keyframe_id_++;
      pending_keyframe_seq_ = next_seq_;
      ++keyframes_since_init_;
    }
  }
  send({next_seq_++, std::move(step)});

  FrameRecord& r = record(*frame);
  r.state = state;
  r.keyframe = reference->keyframe_id;
  r.keyframe_from_frame = keyframe_from_frame;
  r.raw_world_from_frame = raw_previous_;
  r.quality = result.quality;
  r.usage = result.usage;
  publishRecord(r);
}

void TrackingStage::lose(const FramePtr& frame) {
  const bool young = frame->index - init_frame_ < options_.collapse_frames &&
                     keyframes_since_init_ <= options_.collapse_keyframes;
  if (young) {
    // The map collapsed right after initialisation: throw it away and start again.
    log::warn("slam", "map lost " + std::to_string(frame->index - init_frame_) +
                          " frames after initialisation; starting again");
    for (FrameRecord& r : records_)
      if (r.index >= init_frame_) {
        r.state = TrackingState::kInitialising;
        r.keyframe = -1;
      }
    const int seq = next_seq_++;
    sync_seq_ = seq;
    keyframe_features_.clear();
    lost_streak_ = 0;
    send({seq, ResetStep{}});
    context_.counters.update([](SlamStats& s) { ++s.resets; });
    mode_ = Mode::kInitialising;
    initialiser_.reset();
    init_buffer_.clear();
    initialise(frame);
    return;
  }
  mode_ = Mode::kLost;
  relocalise(frame);
}

void TrackingStage::relocalise(const FramePtr& frame) {
  const auto [version, current] = reference();
  std::vector<ReferencePtr> candidates;
  if (current) candidates.push_back(current);
  const std::vector<KeyframePtr> finalised = context_.archive.finalisedBy(version);
  for (auto it = finalised.rbegin(); it != finalised.rend(); ++it) {
    if (static_cast<int>(candidates.size()) >= options_.relocalisation_candidates) break;
    candidates.push_back((*it)->reference);
  }
  const auto relocalisedFrom = [&](const TrackingReference& candidate, const SE3& raw_guess) {
    const TrackingResult result =
        trackSE3(candidate, *frame, raw_guess.inverse() * candidate.raw_world_from_keyframe, {},
                 options_.tracker);
    if (classify(result) != TrackingState::kOk) return false;
    relocaliseAt(frame, candidate, result);
    return true;
  };
  // Each candidate from the last pose; the newest then also from where the last motion, kept
  // up, would have taken the camera by now (a fast pan that outran one frame's guess).
  for (const ReferencePtr& candidate : candidates) {
    if (relocalisedFrom(*candidate, raw_previous_)) return;
    if (have_velocity_ && candidate == candidates.front() &&
        relocalisedFrom(*candidate, predictedPose(frame->timestamp)))
      return;
  }
  // The feature search costs several direct attempts: while lost, every few frames.
  const bool search = lost_streak_++ % options_.relocalisation_feature_interval == 0;
  if (search && relocaliseByFeatures(frame, version)) return;
  FrameRecord& r = record(*frame);
  r.state = TrackingState::kLost;
  publishRecord(r);
}

// Relocalisation anywhere in the map: the frame's ORB corners against keyframes spread over
// the whole archive (only those finalised by `version`, so a file source stays
// deterministic), PnP with each keyframe's depth, and direct tracking from the placements
// with the most inliers to verify one.
bool TrackingStage::relocaliseByFeatures(const FramePtr& frame, int version) {
  const int budget = options_.relocalisation_feature_keyframes;
  if (budget <= 0 || options_.relocalisation_feature_tries <= 0) return false;
  const std::vector<KeyframePtr> finalised = context_.archive.finalisedBy(version);
  if (finalised.empty()) return false;
  const FeatureAlignmentOptions& o = options_.optimiser.features;
  const OrbFeatures frame_features = detectOrb(*frame, o.features);
  std::vector<std::pair<FeaturePlacement, KeyframePtr>> placements;
  const size_t tried = std::min(finalised.size(), static_cast<size_t>(budget));
  for (size_t i = 0; i < tried; ++i) {
    // Evenly spread, the newest always included.
    const KeyframePtr& keyframe = finalised[finalised.size() - 1 - i * finalised.size() / tried];
    auto cached = keyframe_features_.find(keyframe->id);
    if (cached == keyframe_features_.end())
      cached =
          keyframe_features_.emplace(keyframe->id, detectOrb(*keyframe->frame, o.features)).first;
    const FeaturePlacement p =
        placeByFeatures(*keyframe, cached->second, frame_features, frame->camera(), o);
    if (p.valid) placements.emplace_back(p, keyframe);
  }
  std::stable_sort(placements.begin(), placements.end(),
                   [](const auto& a, const auto& b) { return a.first.inliers > b.first.inliers; });
  const size_t tries =
      std::min(placements.size(), static_cast<size_t>(options_.relocalisation_feature_tries));
  for (size_t i = 0; i < tries; ++i) {
    const auto& [placement, keyframe] = placements[i];
    const TrackingResult result =
        trackSE3(*keyframe->reference, *frame, placement.frame_from_keyframe, {}, options_.tracker);
    if (log::enabled(log::Level::Debug))
      log::debug("track", "frame " + std::to_string(frame->index) +
                              " placed by features in keyframe " + std::to_string(keyframe->id) +
                              " (" + std::to_string(placement.inliers) + " inliers): quality " +
                              std::to_string(result.quality));
    if (classify(result) != TrackingState::kOk) continue;
    relocaliseAt(frame, *keyframe->reference, result);
    return true;
  }
  return false;
}

// A new keyframe at `frame`, propagated from the keyframe it was found in.
void TrackingStage::relocaliseAt(const FramePtr& frame, const TrackingReference& candidate,
                                 const TrackingResult& result) {
  const SE3 keyframe_from_frame = result.frame_from_keyframe.inverse();
  const int seq = next_seq_++;
  sync_seq_ = seq;
  pending_keyframe_seq_ = -1;
  send({seq,
        RelocaliseStep{frame, candidate.keyframe_id, next_keyframe_id_++, keyframe_from_frame}});
  mode_ = Mode::kTracking;
  lost_streak_ = 0;
  brightness_ = result.brightness;
  forgetMotion(candidate.raw_world_from_keyframe * keyframe_from_frame, frame->timestamp);
  context_.counters.update([](SlamStats& s) { ++s.relocalisations; });
  FrameRecord& r = record(*frame);
  r.state = TrackingState::kRelocalised;
  r.keyframe = candidate.keyframe_id;
  r.keyframe_from_frame = keyframe_from_frame;
  r.raw_world_from_frame = raw_previous_;
  r.quality = result.quality;
  r.usage = result.usage;
  publishRecord(r);
}

}  // namespace semap::slam
