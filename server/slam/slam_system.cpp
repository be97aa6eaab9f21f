#include "slam/slam_system.h"

#include <algorithm>
#include <chrono>
#include <condition_variable>
#include <map>
#include <mutex>
#include <stdexcept>
#include <thread>

#include "core/bounded_queue.h"
#include "core/log.h"
#include "slam/feature_alignment.h"

namespace semap::slam {
namespace {

using Clock = std::chrono::steady_clock;

double millisecondsSince(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

enum class JobKind { kInitialise, kTrack, kRelocalise, kReset };

// One step for the mapping thread; `seq` numbers the steps (and the depth map versions).
struct MappingJob {
  JobKind kind = JobKind::kTrack;
  int seq = 0;
  FramePtr frame;
  int keyframe = -1;      // kTrack: tracked against; kRelocalise: the keyframe found
  int new_keyframe = -1;  // id for a keyframe this step creates
  SE3 keyframe_from_frame;
  AffineBrightness brightness;                    // of the frame against the keyframe
  bool refine = false;                            // update the depth map with this frame
  std::shared_ptr<const TwoViewResult> two_view;  // kInitialise from features
};

// Depth map versions published by the mapping thread, each readable exactly once it exists.
class ReferenceBoard {
 public:
  void publish(int version, ReferencePtr reference) {
    std::lock_guard lock(mutex_);
    references_[version] = std::move(reference);
    changed_.notify_all();
  }
  // Blocks until `version` exists; older versions are forgotten.
  ReferencePtr waitFor(int version) {
    std::unique_lock lock(mutex_);
    changed_.wait(lock, [&] { return failed_ || references_.count(version) > 0; });
    if (failed_) throw std::runtime_error("slam: the mapping thread stopped");
    references_.erase(references_.begin(), references_.lower_bound(version));
    return references_.at(version);
  }
  // Blocks until `version` or a later one exists; returns the newest and its version, and
  // forgets the older ones (a live tracker takes what mapping has, however far behind).
  std::pair<int, ReferencePtr> waitForNewest(int version) {
    std::unique_lock lock(mutex_);
    changed_.wait(lock, [&] {
      return failed_ || (!references_.empty() && references_.rbegin()->first >= version);
    });
    if (failed_) throw std::runtime_error("slam: the mapping thread stopped");
    references_.erase(references_.begin(), std::prev(references_.end()));
    return *references_.rbegin();
  }
  void fail() {
    std::lock_guard lock(mutex_);
    failed_ = true;
    changed_.notify_all();
  }

 private:
  std::mutex mutex_;
  std::condition_variable changed_;
  std::map<int, ReferencePtr> references_;
  bool failed_ = false;
};

}  // namespace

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

struct SlamSystem::Impl {
  Impl(const PinholeCamera& camera_, const SlamOptions& options_, SlamListener* listener_)
      : camera(camera_),
        options(options_),
        listener(listener_),
        input(static_cast<size_t>(options_.live ? options_.live_queue : options_.queue_capacity)),
        mapping_queue(
            static_cast<size_t>(options_.live ? options_.live_queue : options_.queue_capacity)),
        graph_queue(static_cast<size_t>(options_.queue_capacity)),
        initialiser(options_.initialiser),
        optimiser(options_.optimiser) {}

  PinholeCamera camera;
  SlamOptions options;
  SlamListener* listener;
  BoundedQueue<FramePtr> input;
  BoundedQueue<MappingJob> mapping_queue;
  BoundedQueue<KeyframePtr> graph_queue;  // nullptr = reset
  ReferenceBoard board;
  std::thread tracking_thread, mapping_thread, graph_thread;
  bool finished = false;

  mutable std::mutex error_mutex;
  std::exception_ptr error;  // the first stage error

  mutable std::mutex stats_mutex;
  SlamStats stats;  // guarded by stats_mutex

  // Finalised keyframes with the mapping step that finalised them (for relocalisation).
  mutable std::mutex archive_mutex;
  std::vector<std::pair<int, KeyframePtr>> archive;

  // ---- tracking thread state
  enum class Mode { kInitialising, kTracking, kLost };
  Mode mode = Mode::kInitialising;
  TwoViewInitialiser initialiser;
  std::vector<FramePtr> init_buffer;  // the initialiser's reference and the frames after it
  int next_seq = 1, sync_seq = 0, pending_keyframe_seq = -1, next_keyframe_id = 0;
  int init_frame = -1, keyframes_since_init = 0;
  SE3 raw_previous, raw_before_previous;  // raw_world_from_frame of the last two poses
  bool have_previous = false, have_velocity = false;
  AffineBrightness brightness;   // of the last well-tracked frame, against its keyframe
  int brightness_keyframe = -1;  // that keyframe
  std::vector<FrameRecord> records;
  std::map<int, OrbFeatures> keyframe_features;  // by keyframe id, for relocalisation
  int lost_streak = 0;                           // frames relocalisation has failed on

  // ---- mapping thread state
  std::unique_ptr<DepthMap> depth;
  int current_keyframe = -1, current_parent = -1;
  SE3 current_parent_from_keyframe;
  std::map<int, SE3> raw_world_from_keyframe;
  int snapshot_keyframe = -1;          // the keyframe last shown by keyframeSnapshot
  int refinements_since_snapshot = 0;  // of its depth since then

  MapOptimiser optimiser;

  void fail(std::exception_ptr e) {
    {
      std::lock_guard lock(error_mutex);
      if (!error) error = e;
    }
    input.close();
    mapping_queue.close();
    graph_queue.close();
    board.fail();
  }

  template <typename F>
  void guarded(F&& body) {
    try {
      body();
    } catch (...) {
      fail(std::current_exception());
    }
  }

  FrameRecord& record(const Frame& frame) {
    if (frame.index < 0) throw std::invalid_argument("slam: negative frame index");
    const auto index = static_cast<size_t>(frame.index);
    if (records.size() <= index) records.resize(index + 1);
    FrameRecord& r = records[index];
    r = FrameRecord{};
    r.index = frame.index;
    r.timestamp = frame.timestamp;
    return r;
  }

  void publishRecord(const FrameRecord& r) {
    {
      std::lock_guard lock(stats_mutex);
      if (r.hasPose()) ++stats.frames_tracked;
      if (r.state == TrackingState::kLost) ++stats.frames_lost;
    }
    if (listener) listener->frameTracked(r);
  }

  void rememberPose(const SE3& raw_world_from_frame) {
    raw_before_previous = raw_previous;
    have_velocity = have_previous;
    raw_previous = raw_world_from_frame;
    have_previous = true;
  }

  void forgetMotion(const SE3& raw_world_from_frame) {
    raw_previous = raw_world_from_frame;
    have_previous = true;
    have_velocity = false;
  }

  // ---- tracking thread
  void trackingLoop() {
    while (auto frame = input.pop()) {
      const Clock::time_point start = Clock::now();
      if (mode == Mode::kInitialising)
        initialise(*frame);
      else if (mode == Mode::kLost)
        relocalise(*frame);
      else
        track(*frame);
      std::lock_guard lock(stats_mutex);
      stats.tracking.total_ms += millisecondsSince(start);
      ++stats.tracking.count;
    }
    mapping_queue.close();
  }

  void sendJob(MappingJob job) {
    // Live, a frame that only refines the depth map is skipped when mapping is behind (its
    // pose stands; the next frames refine): the tracker never waits for the depth filter.
    if (options.live && job.kind == JobKind::kTrack && job.new_keyframe < 0 &&
        !mapping_queue.tryPush(job)) {
      std::lock_guard lock(stats_mutex);
      ++stats.frames_not_mapped;
      return;
    }
    if (!mapping_queue.push(std::move(job))) throw std::runtime_error("slam: mapping queue closed");
  }

  void startMap(const FramePtr& keyframe_frame) {
    init_frame = keyframe_frame->index;
    keyframes_since_init = 1;
    mode = Mode::kTracking;
    pending_keyframe_seq = -1;
    brightness = {};
    forgetMotion(SE3());
    FrameRecord& r = record(*keyframe_frame);
    r.state = TrackingState::kOk;
    r.keyframe = next_keyframe_id - 1;
    r.quality = r.usage = 1;
    r.raw_world_from_frame = raw_previous;
    publishRecord(r);
  }

  void initialise(const FramePtr& frame) {
    if (options.initialisation == "random") {
      MappingJob job{JobKind::kInitialise, next_seq, frame};
      job.new_keyframe = next_keyframe_id++;
      sync_seq = next_seq++;
      sendJob(std::move(job));
      startMap(frame);
      return;
    }
    const Clock::time_point start = Clock::now();
    TwoViewResult result;
    const InitialiserStatus status = initialiser.addFrame(frame, &result);
    {
      std::lock_guard lock(stats_mutex);
      stats.initialisation.total_ms += millisecondsSince(start);
      ++stats.initialisation.count;
      if (status == InitialiserStatus::kSucceeded || status == InitialiserStatus::kFailed)
        ++stats.initialisation_attempts;
    }
    if (initialiser.reference() == frame) init_buffer.clear();
    init_buffer.push_back(frame);
    if (status != InitialiserStatus::kSucceeded) {
      FrameRecord& r = record(*frame);
      r.state = status == InitialiserStatus::kWaitingForTranslation
                    ? TrackingState::kWaitingForTranslation
                    : TrackingState::kInitialising;
      publishRecord(r);
      if (static_cast<int>(init_buffer.size()) >= options.max_initialisation_frames) {
        initialiser.reset();  // the next frame becomes the reference
        init_buffer.clear();
      }
      return;
    }
    log::info("slam", "initialised from frames " + std::to_string(result.reference->index) +
                          " and " + std::to_string(frame->index) + " (" +
                          std::to_string(result.pixels.size()) + " triangulated points, parallax " +
                          std::to_string(result.parallax_px) + " px)");
    MappingJob job{JobKind::kInitialise, next_seq, result.reference};
    job.new_keyframe = next_keyframe_id++;
    job.two_view = std::make_shared<TwoViewResult>(std::move(result));
    sync_seq = next_seq++;
    sendJob(std::move(job));
    std::vector<FramePtr> buffered;
    buffered.swap(init_buffer);
    startMap(buffered.front());
    // Tracked and observed like any frame, the stereo frames included: those then count
    // twice, once with the bundle's pose and once with the tracker's. Measured over eight
    // synthetic handheld seeds: mean ATE 1.43 % so, 1.80 % with each observed once.
    for (size_t i = 1; i < buffered.size() && mode == Mode::kTracking; ++i) track(buffered[i]);
  }

  TrackingState classify(const TrackingResult& r) const {
    if (!r.valid || r.quality < options.weak_quality) return TrackingState::kLost;
    return r.quality >= options.ok_quality ? TrackingState::kOk : TrackingState::kWeak;
  }

  int referenceVersion() const { return std::max(next_seq - 2, sync_seq); }

  // The depth map to track against and its version. A file source waits for the one a fixed
  // lag behind (the same input gives the same map); a live one takes the newest there is,
  // waiting only for a new map or a relocalisation to be in it.
  std::pair<int, ReferencePtr> reference() {
    if (options.live) return board.waitForNewest(sync_seq);
    const int version = referenceVersion();
    return {version, board.waitFor(version)};
  }

  void track(const FramePtr& frame) {
    const auto [version, reference] = this->reference();
    if (reference->keyframe_id != brightness_keyframe) {
      // With the prior the brightness is the keyframe's own: a new keyframe is a recent
      // frame, its brightness the next frame's.
      if (options.tracker.brightness_prior > 0) brightness = {};
      brightness_keyframe = reference->keyframe_id;
    }
    const SE3 raw_guess = have_velocity
                              ? raw_previous * (raw_before_previous.inverse() * raw_previous)
                              : raw_previous;
    TrackingResult result =
        trackSE3(*reference, *frame, raw_guess.inverse() * reference->raw_world_from_keyframe,
                 brightness, options.tracker);
    TrackingState state = classify(result);
    if (state == TrackingState::kLost && have_velocity) {
      // The motion model can mislead after a sudden stop: try standing still.
      result =
          trackSE3(*reference, *frame, raw_previous.inverse() * reference->raw_world_from_keyframe,
                   brightness, options.tracker);
      state = classify(result);
    }
    if (log::enabled(log::Level::Debug))
      log::debug("track", "frame " + std::to_string(frame->index) + " keyframe " +
                              std::to_string(reference->keyframe_id) + " quality " +
                              std::to_string(result.quality) + " usage " +
                              std::to_string(result.usage) + " gain " +
                              std::to_string(result.brightness.gain) + " points " +
                              std::to_string(result.points));
    if (state == TrackingState::kLost) {
      lose(frame);
      return;
    }
    const SE3 keyframe_from_frame = result.frame_from_keyframe.inverse();
    rememberPose(reference->raw_world_from_keyframe * keyframe_from_frame);
    if (state == TrackingState::kOk) brightness = result.brightness;

    MappingJob job{JobKind::kTrack, next_seq, frame};
    job.keyframe = reference->keyframe_id;
    job.keyframe_from_frame = keyframe_from_frame;
    job.brightness = result.brightness;
    job.refine = state == TrackingState::kOk;
    if (state == TrackingState::kOk && version >= pending_keyframe_seq) {
      const double distance = keyframe_from_frame.translation().norm() * reference->mean_idepth;
      const double d = distance / options.keyframe_distance;
      const double u = (1.0 - result.usage) / options.keyframe_usage;
      if (d * d + u * u > 1.0) {
        job.new_keyframe = next_keyframe_id++;
        pending_keyframe_seq = next_seq;
        ++keyframes_since_init;
      }
    }
    ++next_seq;
    sendJob(std::move(job));

    FrameRecord& r = record(*frame);
    r.state = state;
    r.keyframe = reference->keyframe_id;
    r.keyframe_from_frame = keyframe_from_frame;
    r.raw_world_from_frame = raw_previous;
    r.quality = result.quality;
    r.usage = result.usage;
    publishRecord(r);
  }

  void lose(const FramePtr& frame) {
    const bool young = frame->index - init_frame < options.collapse_frames &&
                       keyframes_since_init <= options.collapse_keyframes;
    if (young) {
      // The map collapsed right after initialisation: throw it away and start again.
      log::warn("slam", "map lost " + std::to_string(frame->index - init_frame) +
                            " frames after initialisation; starting again");
      for (FrameRecord& r : records)
        if (r.index >= init_frame) {
          r.state = TrackingState::kInitialising;
          r.keyframe = -1;
        }
      MappingJob job{JobKind::kReset, next_seq, frame};
      sync_seq = next_seq++;
      keyframe_features.clear();
      lost_streak = 0;
      sendJob(std::move(job));
      {
        std::lock_guard lock(stats_mutex);
        ++stats.resets;
      }
      mode = Mode::kInitialising;
      initialiser.reset();
      init_buffer.clear();
      initialise(frame);
      return;
    }
    mode = Mode::kLost;
    relocalise(frame);
  }

  void relocalise(const FramePtr& frame) {
    const auto [version, current] = reference();
    std::vector<ReferencePtr> candidates;
    if (current) candidates.push_back(current);
    {
      std::lock_guard lock(archive_mutex);
      for (auto it = archive.rbegin(); it != archive.rend(); ++it) {
        if (static_cast<int>(candidates.size()) >= options.relocalisation_candidates) break;
        if (it->first <= version) candidates.push_back(it->second->reference);
      }
    }
    for (const ReferencePtr& candidate : candidates) {
      const TrackingResult result =
          trackSE3(*candidate, *frame, raw_previous.inverse() * candidate->raw_world_from_keyframe,
                   {}, options.tracker);
      if (classify(result) == TrackingState::kOk) {
        relocaliseAt(frame, *candidate, result);
        return;
      }
    }
    // The feature search costs several direct attempts: while lost, every few frames.
    const bool search = lost_streak++ % options.relocalisation_feature_interval == 0;
    if (search && relocaliseByFeatures(frame, version)) return;
    FrameRecord& r = record(*frame);
    r.state = TrackingState::kLost;
    publishRecord(r);
  }

  // Relocalisation anywhere in the map: the frame's ORB corners against keyframes spread over
  // the whole archive (only those finalised by `version`, so a file source stays
  // deterministic), PnP with each keyframe's depth, and direct tracking from the placements
  // with the most inliers to verify one.
  bool relocaliseByFeatures(const FramePtr& frame, int version) {
    const int budget = options.relocalisation_feature_keyframes;
    if (budget <= 0 || options.relocalisation_feature_tries <= 0) return false;
    std::vector<KeyframePtr> finalised;
    {
      std::lock_guard lock(archive_mutex);
      for (const auto& [seq, keyframe] : archive)
        if (seq <= version) finalised.push_back(keyframe);
    }
    if (finalised.empty()) return false;
    const FeatureAlignmentOptions& o = options.optimiser.features;
    const OrbFeatures frame_features = detectOrb(*frame, o.features);
    std::vector<std::pair<FeaturePlacement, KeyframePtr>> placements;
    const size_t tried = std::min(finalised.size(), static_cast<size_t>(budget));
    for (size_t i = 0; i < tried; ++i) {
      // Evenly spread, the newest always included.
      const KeyframePtr& keyframe = finalised[finalised.size() - 1 - i * finalised.size() / tried];
      auto cached = keyframe_features.find(keyframe->id);
      if (cached == keyframe_features.end())
        cached =
            keyframe_features.emplace(keyframe->id, detectOrb(*keyframe->frame, o.features)).first;
      const FeaturePlacement p =
          placeByFeatures(*keyframe, cached->second, frame_features, frame->camera(), o);
      if (p.valid) placements.emplace_back(p, keyframe);
    }
    std::stable_sort(placements.begin(), placements.end(), [](const auto& a, const auto& b) {
      return a.first.inliers > b.first.inliers;
    });
    const size_t tries =
        std::min(placements.size(), static_cast<size_t>(options.relocalisation_feature_tries));
    for (size_t i = 0; i < tries; ++i) {
      const auto& [placement, keyframe] = placements[i];
      const TrackingResult result = trackSE3(*keyframe->reference, *frame,
                                             placement.frame_from_keyframe, {}, options.tracker);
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
  void relocaliseAt(const FramePtr& frame, const TrackingReference& candidate,
                    const TrackingResult& result) {
    const SE3 keyframe_from_frame = result.frame_from_keyframe.inverse();
    MappingJob job{JobKind::kRelocalise, next_seq, frame};
    job.keyframe = candidate.keyframe_id;
    job.new_keyframe = next_keyframe_id++;
    job.keyframe_from_frame = keyframe_from_frame;
    sync_seq = next_seq++;
    pending_keyframe_seq = -1;
    sendJob(std::move(job));
    mode = Mode::kTracking;
    lost_streak = 0;
    brightness = result.brightness;
    forgetMotion(candidate.raw_world_from_keyframe * keyframe_from_frame);
    {
      std::lock_guard lock(stats_mutex);
      ++stats.relocalisations;
    }
    FrameRecord& r = record(*frame);
    r.state = TrackingState::kRelocalised;
    r.keyframe = candidate.keyframe_id;
    r.keyframe_from_frame = keyframe_from_frame;
    r.raw_world_from_frame = raw_previous;
    r.quality = result.quality;
    r.usage = result.usage;
    publishRecord(r);
  }

  // ---- mapping thread
  void mappingLoop() {
    int last_seq = 0;
    while (auto job = mapping_queue.pop()) {
      const Clock::time_point start = Clock::now();
      last_seq = job->seq;
      switch (job->kind) {
        case JobKind::kInitialise:
          initialiseMap(*job);
          break;
        case JobKind::kTrack:
          mapFrame(*job);
          break;
        case JobKind::kRelocalise:
          relocaliseMap(*job);
          break;
        case JobKind::kReset:
          resetMap();
          break;
      }
      snapshotKeyframe();
      board.publish(job->seq, depth ? TrackingReference::fromDepthMap(
                                          *depth, current_keyframe,
                                          raw_world_from_keyframe.at(current_keyframe))
                                    : nullptr);
      std::lock_guard lock(stats_mutex);
      stats.mapping.total_ms += millisecondsSince(start);
      ++stats.mapping.count;
    }
    if (depth) finaliseKeyframe(last_seq + 1);
    graph_queue.close();
  }

  void initialiseMap(const MappingJob& job) {
    depth = std::make_unique<DepthMap>(job.frame, options.depth);
    if (!job.two_view) {
      depth->initialiseRandom(options.seed);
    } else {
      const TwoViewResult& seed = *job.two_view;
      // Sparse triangulated seeds, then the depth filter over the frames since the reference
      // whose bundle-adjusted poses are good for stereo, in order: each baseline narrows the
      // search for the next, as in tracking. (Stereo against the last view alone searched
      // whole epipolar lines at a wide baseline and mismatched most pixels.)
      for (size_t i = 0; i < seed.pixels.size(); ++i) {
        const float d = seed.idepths[i];
        depth->seed(static_cast<int>(std::lround(seed.pixels[i].x())),
                    static_cast<int>(std::lround(seed.pixels[i].y())), d, 0.01f * d * d);
      }
      for (size_t f = 0; f < seed.frames_from_reference.size(); ++f) {
        if (!seed.stereo[f]) continue;
        depth->observe(*seed.frames_from_reference[f].first, seed.frames_from_reference[f].second);
        depth->regularise();
      }
      depth->scale(1.0f / depth->meanIdepth());  // the first keyframe's mean is 1
    }
    current_keyframe = job.new_keyframe;
    current_parent = -1;
    raw_world_from_keyframe[current_keyframe] = SE3();
  }

  void mapFrame(const MappingJob& job) {
    if (!depth) throw std::logic_error("slam: a tracked frame without a map");
    const SE3 current_from_frame = raw_world_from_keyframe.at(current_keyframe).inverse() *
                                   raw_world_from_keyframe.at(job.keyframe) *
                                   job.keyframe_from_frame;
    if (job.new_keyframe >= 0) {
      const int parent = current_keyframe;
      DepthMap next = depth->propagate(job.frame, current_from_frame.inverse());
      finaliseKeyframe(job.seq);
      depth = std::make_unique<DepthMap>(std::move(next));
      current_keyframe = job.new_keyframe;
      current_parent = parent;
      current_parent_from_keyframe = current_from_frame;
      raw_world_from_keyframe[current_keyframe] =
          raw_world_from_keyframe.at(job.keyframe) * job.keyframe_from_frame;
    } else if (job.refine) {
      depth->observe(*job.frame, current_from_frame.inverse(), job.brightness);
      depth->regularise();
      ++refinements_since_snapshot;
    }
  }

  void relocaliseMap(const MappingJob& job) {
    std::shared_ptr<const DepthMap> source;
    if (job.keyframe == current_keyframe && depth) {
      source = std::make_shared<DepthMap>(*depth);
    } else {
      std::lock_guard lock(archive_mutex);
      for (const auto& [seq, keyframe] : archive)
        if (keyframe->id == job.keyframe) source = keyframe->depth;
    }
    if (!source) throw std::logic_error("slam: relocalised against an unknown keyframe");
    if (depth) finaliseKeyframe(job.seq);
    depth =
        std::make_unique<DepthMap>(source->propagate(job.frame, job.keyframe_from_frame.inverse()));
    current_keyframe = job.new_keyframe;
    current_parent = job.keyframe;
    current_parent_from_keyframe = job.keyframe_from_frame;
    raw_world_from_keyframe[current_keyframe] =
        raw_world_from_keyframe.at(job.keyframe) * job.keyframe_from_frame;
  }

  void resetMap() {
    depth.reset();
    current_keyframe = -1;
    snapshot_keyframe = -1;
    raw_world_from_keyframe.clear();
    {
      std::lock_guard lock(archive_mutex);
      archive.clear();
    }
    // The listener hears of the reset in order with the keyframes (both from this thread).
    if (listener) listener->mapReset();
    graph_queue.push(nullptr);
  }

  // The keyframe being refined, as it is now (a copy of its depth; no tracking reference).
  std::shared_ptr<Keyframe> currentKeyframe() const {
    auto keyframe = std::make_shared<Keyframe>();
    keyframe->id = current_keyframe;
    keyframe->frame = depth->keyframe();
    keyframe->depth = std::make_shared<const DepthMap>(*depth);
    keyframe->raw_world_from_keyframe = raw_world_from_keyframe.at(current_keyframe);
    keyframe->parent = current_parent;
    keyframe->parent_from_keyframe = current_parent_from_keyframe;
    return keyframe;
  }

  // A new keyframe's first snapshot, then one every keyframe_snapshot_every refinements.
  void snapshotKeyframe() {
    const int every = options.keyframe_snapshot_every;
    if (listener == nullptr || every <= 0 || !depth) return;
    if (current_keyframe == snapshot_keyframe && refinements_since_snapshot < every) return;
    snapshot_keyframe = current_keyframe;
    refinements_since_snapshot = 0;
    listener->keyframeSnapshot(currentKeyframe());
  }

  void finaliseKeyframe(int seq) {
    const std::shared_ptr<Keyframe> keyframe = currentKeyframe();
    keyframe->reference = TrackingReference::fromDepthMap(
        *depth, current_keyframe, keyframe->raw_world_from_keyframe, /*dense=*/true);
    {
      std::lock_guard lock(archive_mutex);
      archive.emplace_back(seq, keyframe);
    }
    {
      std::lock_guard lock(stats_mutex);
      ++stats.keyframes;
    }
    // The keyframe goes on now, not after the graph thread's optimiser (the window bundle and
    // the pose graph take up to a second at 640x480, and it may still be at the previous
    // keyframe): the pipeline fuses with the tracking-chained pose, and the optimised ones
    // follow in posesUpdated.
    if (listener)
      listener->keyframeFinalised(keyframe,
                                  {keyframe->id, Sim3(keyframe->raw_world_from_keyframe), 0});
    graph_queue.push(keyframe);
  }

  // ---- graph thread
  void graphLoop() {
    while (auto item = graph_queue.pop()) {
      const Clock::time_point start = Clock::now();
      const KeyframePtr& keyframe = *item;
      if (!keyframe) {
        optimiser.reset();
        continue;
      }
      const std::vector<KeyframePose> changed = optimiser.addKeyframe(keyframe);
      if (listener && changed.size() > 1) listener->posesUpdated(changed);
      std::lock_guard lock(stats_mutex);
      stats.graph.total_ms += millisecondsSince(start);
      ++stats.graph.count;
    }
  }
};

SlamSystem::SlamSystem(const PinholeCamera& camera, const SlamOptions& options,
                       SlamListener* listener) {
  options.validate();
  camera.validate();
  impl_ = std::make_unique<Impl>(camera, options, listener);
  Impl* impl = impl_.get();
  impl->tracking_thread = std::thread([impl] { impl->guarded([impl] { impl->trackingLoop(); }); });
  impl->mapping_thread = std::thread([impl] { impl->guarded([impl] { impl->mappingLoop(); }); });
  impl->graph_thread = std::thread([impl] { impl->guarded([impl] { impl->graphLoop(); }); });
}

SlamSystem::~SlamSystem() {
  if (!impl_->finished) {
    impl_->fail(std::make_exception_ptr(std::runtime_error("slam: stopped")));
    for (std::thread* t : {&impl_->tracking_thread, &impl_->mapping_thread, &impl_->graph_thread})
      if (t->joinable()) t->join();
  }
}

void SlamSystem::addFrame(FramePtr frame) {
  if (impl_->finished) throw std::logic_error("slam: addFrame after finish");
  impl_->camera.checkImageSize(frame->grey().cols, frame->grey().rows);
  {
    std::lock_guard lock(impl_->stats_mutex);
    ++impl_->stats.frames_in;
  }
  const int dropped = impl_->options.live ? impl_->input.pushEvictingOldest(std::move(frame))
                                          : (impl_->input.push(std::move(frame)) ? 0 : -1);
  if (dropped < 0) {
    std::lock_guard lock(impl_->error_mutex);
    if (impl_->error) std::rethrow_exception(impl_->error);
  }
  if (dropped != 0) {
    {
      std::lock_guard stats_lock(impl_->stats_mutex);
      ++impl_->stats.frames_dropped;
    }
    if (impl_->listener != nullptr) impl_->listener->frameDropped();
  }
}

void SlamSystem::finish() {
  if (impl_->finished) return;
  impl_->input.close();
  impl_->tracking_thread.join();
  impl_->mapping_thread.join();
  impl_->graph_thread.join();
  impl_->finished = true;
  std::lock_guard lock(impl_->error_mutex);
  if (impl_->error) std::rethrow_exception(impl_->error);
}

const std::vector<FrameRecord>& SlamSystem::frames() const { return impl_->records; }

std::vector<std::pair<double, Sim3>> SlamSystem::trajectory() const {
  std::vector<std::pair<double, Sim3>> out;
  for (const FrameRecord& r : impl_->records) {
    if (!r.hasPose() || !impl_->optimiser.hasKeyframe(r.keyframe)) continue;
    out.emplace_back(r.timestamp,
                     impl_->optimiser.worldFromKeyframe(r.keyframe) * Sim3(r.keyframe_from_frame));
  }
  return out;
}

std::vector<std::pair<KeyframePtr, KeyframePose>> SlamSystem::keyframes() const {
  std::map<int, KeyframePtr> by_id;
  {
    std::lock_guard lock(impl_->archive_mutex);
    for (const auto& [seq, keyframe] : impl_->archive) by_id[keyframe->id] = keyframe;
  }
  std::vector<std::pair<KeyframePtr, KeyframePose>> out;
  for (const KeyframePose& pose : impl_->optimiser.poses())
    if (by_id.count(pose.id)) out.emplace_back(by_id[pose.id], pose);
  return out;
}

SlamStats SlamSystem::stats() const {
  std::lock_guard lock(impl_->stats_mutex);
  SlamStats s = impl_->stats;
  s.optimiser = impl_->optimiser.stats();
  return s;
}

const PinholeCamera& SlamSystem::camera() const { return impl_->camera; }

}  // namespace semap::slam
