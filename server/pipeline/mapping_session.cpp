#include "pipeline/mapping_session.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <deque>
#include <filesystem>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <stdexcept>
#include <thread>

#include "core/bounded_queue.h"
#include "gpu/context.h"
#include "map/gpu_semantic_map.h"
#include "semantics/segmentation_worker.h"

namespace semap::pipeline {
namespace {

namespace fs = std::filesystem;

// A segmented keyframe on its way to the semantic thread, a snapshot of one still refined
// (preview), or (keyframe empty) a pose update for the publisher.
struct SemanticTask {
  slam::KeyframePtr keyframe;
  std::shared_ptr<const ScoreMap> scores;
  int generation = 0;  // the SLAM map it belongs to (a reset starts a new one)
  std::vector<slam::KeyframePose> poses;
  std::chrono::steady_clock::time_point finalised;  // when SLAM finalised the keyframe
  int snapshot = -1;  // a preview's: the keyframe's how-manieth snapshot; -1 = the final keyframe
};

// Joins the stages: it is the SLAM listener (mapping thread), the segmentation worker's
// callback (segmentation thread) and runs the semantic thread.
class Session : public slam::SlamListener {
  struct Pending;

 public:
  Session(const MappingOptions& options, MapPublisher* publisher, SessionSegmenter segmentation,
          MappingResult& result)
      : options_(options),
        publisher_(publisher),
        result_(result),
        context_({.device = options.device}),
        tasks_(kSemanticQueue) {
    result_.classes = segmentation.classes;
    result_.segmenter = segmentation.segmenter->describe();
    result_.model = segmentation.model;
    map_ = makeMap();
    worker_ = std::make_unique<semantics::SegmentationWorker>(
        std::move(segmentation.segmenter),
        [this](semantics::SegmentationWorker::Result r) { segmented(std::move(r)); });
    semantic_thread_ = std::thread([this] { semanticLoop(); });
  }

  ~Session() override { stop(); }

  // SLAM's mapping thread. A keyframe is segmented once, from its first snapshot or else
  // when it is final, and goes to the semantic thread once it is both final and segmented.
  void keyframeSnapshot(const slam::KeyframePtr& snapshot) override {
    const int index = snapshot->frame->index;
    std::optional<SemanticTask> preview;
    bool first = false;
    {
      std::lock_guard lock(mutex_);
      Pending& p = pendingLocked(index, &first);
      p.snapshot = snapshot;
      ++p.snapshots;
      if (p.scores) preview = previewLocked(p);
    }
    // The CNN starts on the image now, not once its depth is final: a second sooner in the map.
    if (first) worker_->submit({snapshot->frame->colour, index, snapshot->frame->name});
    if (preview) tasks_.tryPush(std::move(*preview));  // a busy semantic thread skips it
  }
  void keyframeFinalised(const slam::KeyframePtr& keyframe, const slam::KeyframePose&) override {
    const int index = keyframe->frame->index;
    std::optional<SemanticTask> ready;
    bool first = false;
    {
      std::lock_guard lock(mutex_);
      Pending& p = pendingLocked(index, &first);
      p.keyframe = keyframe;
      p.finalised = std::chrono::steady_clock::now();
      if (p.failed)
        pending_.erase(index);  // its segmentation failed (and was counted): skipped
      else if (p.scores)
        ready = finalLocked(index);
    }
    if (first) worker_->submit({keyframe->frame->colour, index, keyframe->frame->name});
    if (ready) tasks_.push(std::move(*ready));
  }
  void mapReset() override {
    ++generation_;
    // The keyframe SLAM was refining is dropped unfinished.
    std::lock_guard lock(mutex_);
    std::erase_if(pending_, [](const auto& entry) { return !entry.second.keyframe; });
  }
  // SLAM's tracking thread.
  void calibrated(const Calibration& calibration) override {
    if (publisher_ != nullptr) publisher_->calibrated(calibration);
  }
  void frameTracked(const slam::FrameRecord& record) override {
    if (publisher_ != nullptr) publisher_->frameTracked(record);
  }
  void frameDropped() override {
    if (publisher_ != nullptr) publisher_->frameDropped();
  }
  // SLAM's graph thread. Only the publisher hears of it before the end: fusion keeps the
  // tracking poses (see the header).
  void posesUpdated(const std::vector<slam::KeyframePose>& poses) override {
    if (publisher_ != nullptr) tasks_.push({nullptr, {}, generation_.load(), poses});
  }

  // Waits for every stage; rethrows a semantic-thread error.
  void finish() {
    worker_->finish();
    tasks_.close();
    if (semantic_thread_.joinable()) semantic_thread_.join();
    if (error_) std::rethrow_exception(error_);
  }

  // After finish(): the optimised poses place the map; the CRF runs; the points come home.
  void complete(const slam::SlamSystem& system) {
    std::vector<slam::KeyframePose> poses;
    for (const auto& [keyframe, pose] : system.keyframes()) {
      map_->setKeyframePose(static_cast<uint32_t>(keyframe->id), pose.world_from_keyframe);
      poses.push_back(pose);
    }
    if (publisher_ != nullptr) publisher_->posesUpdated(poses);
    map_->updateWorldPoints();
    updateMedianDepth();
    if (options_.crf != CrfSchedule::Off && map_->size() > 0)
      regularise(map::GpuSemanticMap::CrfScope::WholeMap);
    const std::vector<Eigen::Vector4f> world = map_->worldPositions();
    const std::vector<uint32_t> label = map_->labels(), crf_label = map_->crfLabels();
    const std::vector<float> confidence = map_->confidences(),
                             crf_confidence = map_->crfConfidences();
    result_.points.reserve(world.size());
    for (size_t i = 0; i < world.size(); ++i) {
      if (world[i].w() == 0.0f) continue;  // its keyframe left the optimised map
      result_.points.push_back({world[i].head<3>(), colour_[i], static_cast<uint8_t>(label[i]),
                                static_cast<uint8_t>(crf_label[i]), confidence[i],
                                crf_confidence[i], keyframe_of_[i], dynamic_[i]});
    }
    result_.keyframes_segmented = static_cast<int>(worker_->stats().segmented);
  }

 private:
  // Keyframes waiting for the semantic thread: a few keep the GPU busy, and backpressure
  // reaches SLAM through the segmentation queue, so a file source loses nothing.
  static constexpr size_t kSemanticQueue = 4;

  std::unique_ptr<map::GpuSemanticMap> makeMap() {
    return std::make_unique<map::GpuSemanticMap>(
        context_, map::SemanticMapOptions{.classes = static_cast<uint32_t>(result_.classes.size()),
                                          .fusion_path = options_.fusion_path});
  }

  void stop() {
    if (worker_) worker_->finish();
    tasks_.close();
    if (semantic_thread_.joinable()) semantic_thread_.join();
  }

  // The segmentation thread.
  void segmented(semantics::SegmentationWorker::Result r) {
    const int index = static_cast<int>(r.frame_index);
    std::optional<SemanticTask> task;
    {
      std::lock_guard lock(mutex_);
      const auto it = pending_.find(index);
      if (it == pending_.end()) return;
      Pending& p = it->second;
      if (!r.segmentation) {
        ++result_.keyframes_failed;
        result_.warnings.push_back("keyframe at frame " + std::to_string(r.frame_index) +
                                   " not segmented, skipped: " + r.error);
        if (p.keyframe)
          pending_.erase(it);
        else
          p.failed = true;  // its finalisation drops it
        return;
      }
      result_.segmentation.add(r.segmentation->milliseconds);
      p.scores = std::make_shared<const ScoreMap>(std::move(r.segmentation->scores));
      if (p.keyframe)
        task = finalLocked(index);
      else if (p.snapshot)
        task = previewLocked(p);
    }
    if (!task) return;
    if (task->snapshot >= 0)
      tasks_.tryPush(std::move(*task));
    else
      tasks_.push(std::move(*task));
  }

  // A keyframe on its way through segmentation; `created` says whether it is new here.
  Pending& pendingLocked(int index, bool* created) {
    const auto [it, inserted] = pending_.try_emplace(index);
    if (inserted) it->second.generation = generation_.load();
    *created = inserted;
    return it->second;
  }
  SemanticTask previewLocked(const Pending& p) const {
    return {p.snapshot, p.scores, p.generation, {}, {}, p.snapshots};
  }
  // The keyframe, final and segmented, leaves pending_.
  SemanticTask finalLocked(int index) {
    const auto it = pending_.find(index);
    SemanticTask task{
        it->second.keyframe, it->second.scores, it->second.generation, {}, it->second.finalised};
    pending_.erase(it);
    return task;
  }

  // The semantic thread: owns the GPU map until finish().
  void semanticLoop() {
    while (auto task = tasks_.pop()) {
      if (error_) continue;  // drain, so that no stage blocks on a full queue
      try {
        handle(*task);
      } catch (...) {
        error_ = std::current_exception();
      }
    }
    if (error_ || !waiting_) return;
    try {
      insert(*waiting_, nullptr);
    } catch (...) {
      error_ = std::current_exception();
    }
    waiting_.reset();
  }

  // The map's reference scale for the CRF: the median depth of its points in their keyframes.
  void updateMedianDepth() {
    if (depths_.empty()) return;
    std::nth_element(depths_.begin(), depths_.begin() + depths_.size() / 2, depths_.end());
    result_.median_depth = depths_[depths_.size() / 2];
  }

  void regularise(map::GpuSemanticMap::CrfScope scope) {
    const auto start = std::chrono::steady_clock::now();
    map_->regularise(options_.crf_options.resolved(result_.median_depth), &result_.crf, scope,
                     options_.crf_path);
    result_.crf_latency.add(millisecondsSince(start));
    result_.crf_run_points.push_back(map_->lastCrfPoints());
    result_.crf_ran = true;
    ++result_.crf_runs;
    publishLabels(LabelLayer::Crf);
  }

  void publishLabels(LabelLayer layer) {
    if (publisher_ == nullptr) return;
    const bool crf = layer == LabelLayer::Crf;
    const std::vector<uint32_t> labels = crf ? map_->crfLabels() : map_->labels();
    const std::vector<float> confidences = crf ? map_->crfConfidences() : map_->confidences();
    publisher_->labelsUpdated(layer, labels, confidences);
  }

  // The semantic thread's map starts again for SLAM's map `generation`.
  void startGeneration(int generation) {
    map_ = makeMap();
    colour_.clear(), keyframe_of_.clear(), depths_.clear(), dynamic_.clear();
    history_.clear(), earlier_views_.clear();
    waiting_.reset();
    result_.keyframe_labels.clear();
    generation_in_map_ = generation;
    last_final_frame_ = -1;
    ++result_.map_resets;
    if (publisher_ != nullptr) publisher_->mapReset();
  }

  static bool scoresFit(const ScoreMap& scores, const PinholeCamera& camera) {
    return scores.width == camera.width && scores.height == camera.height;
  }

  void handle(const SemanticTask& task) {
    if (!task.keyframe) {
      publisher_->posesUpdated(task.poses);
      return;
    }
    if (task.snapshot >= 0) return preview(task);
    if (task.generation != generation_in_map_) startGeneration(task.generation);
    const slam::Keyframe& kf = *task.keyframe;
    const PinholeCamera& camera = kf.frame->camera();
    last_final_frame_ = std::max(last_final_frame_, kf.frame->index);
    if (!scoresFit(*task.scores, camera)) {
      std::lock_guard lock(mutex_);
      ++result_.keyframes_failed;
      result_.warnings.push_back("keyframe at frame " + std::to_string(kf.frame->index) +
                                 ": scores of " + std::to_string(task.scores->width) + "x" +
                                 std::to_string(task.scores->height) + " for a " +
                                 std::to_string(camera.width) + "x" +
                                 std::to_string(camera.height) + " keyframe, skipped");
      return;
    }
    const auto start = std::chrono::steady_clock::now();
    Prepared next{task, {Sim3(kf.raw_world_from_keyframe), camera, {}, {}}, 0};
    slam::inverseDepthImages(kf, &next.view.inverse_depth, &next.view.sigma);
    next.milliseconds = millisecondsSince(start);
    // A keyframe's points enter the map once the next keyframe can show which of them moved.
    if (!options_.motion_waits_for_next) return insert(next, nullptr);
    if (waiting_) insert(*waiting_, &next.view);
    waiting_ = std::move(next);
  }

  // A snapshot of the keyframe SLAM refines: its points with its own labels, for the publisher.
  // Keyframes are final in the order of their frames, so one at or before the last final
  // frame is stale, as is a snapshot older than one already shown.
  void preview(const SemanticTask& task) {
    const slam::Keyframe& kf = *task.keyframe;
    const int index = kf.frame->index;
    if (publisher_ == nullptr || task.generation < generation_in_map_) return;
    if (task.generation > generation_in_map_) startGeneration(task.generation);
    if (index <= last_final_frame_ || (index == previewed_frame_ && task.snapshot <= previewed_))
      return;
    if (!scoresFit(*task.scores, kf.frame->camera())) return;  // the final keyframe says why
    previewed_frame_ = index, previewed_ = task.snapshot;
    const std::vector<slam::KeyframePoint> found = slam::keyframePoints(kf, options_.points);
    std::vector<map::MapPoint> points;
    std::vector<uint8_t> labels;
    std::vector<float> confidences;
    points.reserve(found.size()), labels.reserve(found.size()), confidences.reserve(found.size());
    for (const slam::KeyframePoint& p : found) {
      const int label = task.scores->argmax(p.x, p.y);
      points.push_back({static_cast<uint32_t>(kf.id),
                        p.position,
                        Eigen::Vector3f::Zero(),
                        {p.r, p.g, p.b},
                        false});
      labels.push_back(static_cast<uint8_t>(label));
      confidences.push_back(task.scores->pixel(p.x, p.y)[label] / 255.0f);
    }
    publisher_->keyframePreviewed({kf.id, Sim3(kf.raw_world_from_keyframe), kf.frame->camera(),
                                   kf.frame->timestamp, points, labels, confidences});
  }

  // A keyframe with its inverse depth, waiting for the next one.
  struct Prepared {
    SemanticTask task;
    map::DepthView view;  // its pose (tracking-chained), camera and inverse depth
    double milliseconds = 0;
  };

  // Adds a keyframe's points to the map and fuses: its scores into its points and the
  // earlier ones it sees, the last fusion_history keyframes' scores into its points.
  // `later`: the next keyframe's view, for the motion check (null at the end).
  void insert(const Prepared& prepared, const map::DepthView* later) {
    const auto start = std::chrono::steady_clock::now();
    const slam::Keyframe& kf = *prepared.task.keyframe;
    const PinholeCamera& camera = prepared.view.camera;
    const Sim3& world_from_keyframe = prepared.view.world_from_camera;
    const cv::Mat normals =
        map::normalsFromInverseDepth(prepared.view.inverse_depth, camera, options_.normals);
    const std::vector<slam::KeyframePoint> found = slam::keyframePoints(kf, options_.points);
    const std::vector<bool> moving = movingPoints(found, world_from_keyframe, later);
    // Static points first, then dynamic ones: each group is a run of its own for fusion.
    std::vector<map::MapPoint> points;
    for (const bool dynamic : {false, true})
      for (size_t i = 0; i < found.size(); ++i) {
        if (moving[i] != dynamic) continue;
        const slam::KeyframePoint& p = found[i];
        const cv::Vec3f n = normals.at<cv::Vec3f>(p.y, p.x);
        points.push_back({static_cast<uint32_t>(kf.id),
                          p.position,
                          {n[0], n[1], n[2]},
                          {p.r, p.g, p.b},
                          dynamic});
        colour_.push_back({p.r, p.g, p.b});
        keyframe_of_.push_back(kf.id);
        depths_.push_back(p.position.z());
        dynamic_.push_back(dynamic);
      }
    if (options_.motion_views > 0) {
      earlier_views_.push_back(prepared.view);
      if (earlier_views_.size() > static_cast<size_t>(options_.motion_views))
        earlier_views_.pop_front();
    }
    map_->setKeyframePose(static_cast<uint32_t>(kf.id), world_from_keyframe);
    const uint64_t first = map_->addPoints(points);
    map::GpuObservation observation =
        map_->upload({static_cast<uint32_t>(kf.id), camera, prepared.view.inverse_depth,
                      prepared.view.sigma, *prepared.task.scores});
    result_.fusion_on_cpu = map_->fuse(observation).on_cpu;
    for (const map::GpuObservation& earlier : history_) map_->fuse(earlier, first);
    if (options_.fusion_history > 0) {
      history_.push_back(std::move(observation));
      if (history_.size() > static_cast<size_t>(options_.fusion_history)) history_.pop_front();
    }
    result_.fusion.add(prepared.milliseconds + millisecondsSince(start));
    result_.keyframe_to_map.add(millisecondsSince(prepared.task.finalised));
    const cv::Mat labels = semantics::argmaxLabels(*prepared.task.scores);
    result_.keyframe_labels.push_back({kf.id, kf.frame->index, kf.frame->name, labels});
    if (publisher_ != nullptr) {
      publisher_->keyframeAdded({kf.id, first, world_from_keyframe, camera, kf.frame->timestamp,
                                 points, kf.frame->colour, labels});
      publishLabels(LabelLayer::Fused);
    }
    if (options_.crf == CrfSchedule::Periodic && ++keyframes_since_crf_ >= options_.crf_every) {
      updateMedianDepth();
      regularise(options_.periodic_crf_scope);
      keyframes_since_crf_ = 0;
    }
  }

  // Which of a keyframe's points the keyframes before it and the next one show to be moving.
  // Both sides are needed: a car driving ahead of the camera hides behind itself as seen
  // from earlier keyframes (no contradiction), and only later ones look through it.
  std::vector<bool> movingPoints(const std::vector<slam::KeyframePoint>& found,
                                 const Sim3& world_from_keyframe,
                                 const map::DepthView* later) const {
    std::vector<bool> moving(found.size(), false);
    if (options_.motion_views <= 0) return moving;
    std::vector<map::DepthView> views(earlier_views_.begin(), earlier_views_.end());
    if (later != nullptr) views.push_back(*later);
    if (views.empty()) return moving;
    std::vector<map::TestedPoint> tested;
    tested.reserve(found.size());
    for (const slam::KeyframePoint& p : found) tested.push_back({p.position, p.idepth_std});
    const std::vector<map::MotionVerdict> verdicts =
        map::checkMotion(tested, world_from_keyframe, views, options_.motion);
    for (size_t i = 0; i < found.size(); ++i) moving[i] = verdicts[i].dynamic;
    return moving;
  }

  struct Pending {
    slam::KeyframePtr keyframe;  // once final
    slam::KeyframePtr snapshot;  // the newest while it is refined
    int snapshots = 0;
    std::shared_ptr<const ScoreMap> scores;  // once segmented
    bool failed = false;                     // not segmented
    int generation = 0;
    std::chrono::steady_clock::time_point finalised;
  };

  const MappingOptions& options_;
  MapPublisher* publisher_;
  MappingResult& result_;
  gpu::Context context_;
  std::unique_ptr<map::GpuSemanticMap> map_;
  std::unique_ptr<semantics::SegmentationWorker> worker_;
  BoundedQueue<SemanticTask> tasks_;
  std::thread semantic_thread_;
  std::exception_ptr error_;  // the semantic thread's; read after it is joined

  std::mutex mutex_;  // pending_, and result_'s counters shared with the segmentation thread
  std::map<int, Pending> pending_;  // by frame index
  std::atomic<int> generation_{0};

  // The semantic thread's, per map point.
  int generation_in_map_ = 0;
  int keyframes_since_crf_ = 0;
  std::vector<std::array<uint8_t, 3>> colour_;
  std::vector<int> keyframe_of_;
  std::vector<float> depths_;
  std::vector<bool> dynamic_;
  std::deque<map::GpuObservation> history_;    // the last fusion_history observations
  std::deque<map::DepthView> earlier_views_;   // the last motion_views keyframes in the map
  std::optional<Prepared> waiting_;            // the newest keyframe, not yet in the map
  int last_final_frame_ = -1;                  // the frame of the newest final keyframe
  int previewed_frame_ = -1, previewed_ = -1;  // the keyframe last previewed, its snapshot
};

}  // namespace

MappingResult runMapping(const MappingOptions& options, SessionSegmenter segmentation,
                         MapPublisher* publisher, const std::function<void(int, int)>& progress,
                         slam::FrameSource* source) {
  if (segmentation.segmenter == nullptr) throw std::invalid_argument("no segmenter given");
  MappingResult result;
  options.crf_options.validate(static_cast<int>(segmentation.classes.size()));
  options.motion.validate();
  if (options.motion_views < 0 || options.motion_views > 16)
    throw std::invalid_argument("motion_views must be in [0, 16]");
  if (publisher != nullptr) publisher->started(segmentation.classes);
  Session session(options, publisher, std::move(segmentation), result);
  result.slam = slam::runSlam(options.run, progress, &session, source);
  session.finish();
  session.complete(*result.slam.system);
  return result;
}

}  // namespace semap::pipeline
